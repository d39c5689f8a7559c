"""Certification over a region of poses under the full model: :func:`certify` (branch and
bound with rigorous enclosures, :mod:`~mechtol.certification.bounds`) and
:func:`synthesize_certified` (synthesise, certify, add the counterexample, repeat)."""

from .certify import VERDICTS, Certificate, certify
from .loop import CertifiedTable, synthesize_certified
from .region import Region
from .search import WorstFound, search_worst

__all__ = ["VERDICTS", "Certificate", "CertifiedTable", "Region", "WorstFound", "certify",
           "search_worst", "synthesize_certified"]  # fmt: skip
