"""Study-file sections beyond the worst-case table: the region of poses to certify
(``[poses] region``) and the statistical target (``[synthesis.statistical]``), read into SI
values with ``file:line: key`` errors."""

from __future__ import annotations

import fnmatch
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from .spec import SpecError, StudySpec, locate

__all__ = ["Statistical", "parse_rate", "region_of", "statistical_of"]

_RATE_UNITS = {"ppm": 1e-6, "ppb": 1e-9, "%": 1e-2}


@dataclass(frozen=True)
class Statistical:
    """The statistical target of a study.

    Attributes
    ----------
    reject_rate : float
        Largest reject rate allowed at any pose (a fraction: 1e-3 for ``"1000 ppm"``).
    distribution : {"normal", "uniform", "truncnormal"}
        How each parameter's error is distributed within its tolerance.
    k : tuple of float
        ``Δ = k σ`` per varying parameter (normal and truncated normal).
    text : str
        The rate as the study file writes it.
    """

    reject_rate: float
    distribution: str
    k: tuple[float, ...]
    text: str


def parse_rate(value: str | float) -> float:
    """A reject rate with its unit: ``"1000 ppm"``, ``"3.4 ppm"``, ``"0.27 %"``, ``"10 ppb"``.

    >>> parse_rate("1000 ppm"), parse_rate("0.27 %")
    (0.001, 0.0027)
    """
    if not isinstance(value, str):
        raise ValueError(f"{value!r} has no unit; write the rate as '1000 ppm' or '0.1 %'")
    m = re.fullmatch(r"\s*([0-9.eE+-]+)\s*(ppm|ppb|%)\s*", value)
    try:
        rate = float(m.group(1)) * _RATE_UNITS[m.group(2)] if m else float("nan")
    except ValueError:
        rate = float("nan")
    if not 0 < rate < 1:
        raise ValueError(f"{value!r} is not a reject rate between 0 and 100 % (write it as "
                         "'1000 ppm', '3.4 ppm' or '0.27 %')")  # fmt: skip
    return rate


def statistical_of(spec: StudySpec, names, path: Path, text: str) -> Statistical | None:
    """The ``[synthesis.statistical]`` section, or None."""
    sec = spec.synthesis.statistical
    if sec is None:
        return None
    try:
        rate = parse_rate(sec.reject_rate)
    except ValueError as exc:
        where = locate(text, path, "synthesis", "statistical", "reject_rate")
        raise SpecError(f"{where}: synthesis.statistical.reject_rate: {exc}") from None
    items = sec.k.items() if isinstance(sec.k, dict) else [("*", sec.k)]
    k = [3.0] * len(names)
    where = locate(text, path, "synthesis", "statistical", "k")
    for pattern, v in items:  # a later pattern overrides an earlier one
        hits = [i for i, n in enumerate(names) if fnmatch.fnmatch(n, pattern)]
        if not hits:
            raise SpecError(f"{where}: synthesis.statistical.k: {pattern!r} matches no varying "
                            "parameter")  # fmt: skip
        if not 0 < v <= 20:
            raise SpecError(f"{where}: synthesis.statistical.k for {pattern!r}: {v:g} must be "
                            "in (0, 20] (Δ = k σ; k = 3 is Cp = 1)")  # fmt: skip
        for i in hits:
            k[i] = float(v)
    return Statistical(rate, sec.distribution, tuple(k), str(sec.reject_rate))


def region_of(spec: StudySpec, chain, angle: float, path: Path, text: str) -> NDArray | None:
    """``[poses] region`` as joint ranges in SI, ``(dof, 2)``, or None."""
    reg = spec.poses.region
    if reg is None:
        return None
    where = locate(text, path, "poses", "region")
    if len(reg.ranges) != chain.dof:
        raise SpecError(f"{where}: poses.region.ranges: {len(reg.ranges)} rows for the "
                        f"{chain.dof} joints of {chain.name}; give one [low, high] per joint "
                        "(low = high fixes a joint)")  # fmt: skip
    rev = np.array([t == "revolute" for t in chain.joint_types])
    R = np.array(reg.ranges, dtype=float) * np.where(rev, angle, 1.0)[:, None]
    lim = chain.limits
    if lim is not None:
        out = np.flatnonzero((R[:, 0] < lim[:, 0] - 1e-12) | (R[:, 1] > lim[:, 1] + 1e-12))
        if out.size:
            i = int(out[0])
            k = angle if rev[i] else 1.0
            lim_text = f"[{lim[i, 0] / k:.6g}, {lim[i, 1] / k:.6g}]"
            raise SpecError(f"{where}: poses.region.ranges row {i} ({reg.ranges[i]}) leaves the "
                            f"limits {lim_text} of joint {i + 1} of {chain.name}")  # fmt: skip
    return R
