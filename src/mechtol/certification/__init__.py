"""Certification over a region of poses under the full model: :func:`certify` (branch and
bound with rigorous enclosures, :mod:`~mechtol.certification.bounds`) and
:func:`synthesize_certified` (synthesise, certify, add the counterexample, repeat)."""

from .certify import VERDICTS, Certificate, certify
from .region import Region

__all__ = ["VERDICTS", "Certificate", "Region", "certify"]
