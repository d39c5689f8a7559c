"""Study-file sections beyond the worst-case table: the region of poses to certify
(``[poses] region``) and the statistical target (``[synthesis.statistical]``, as
:class:`StatisticalSettings`), read into SI values with ``file:line: key`` errors."""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from .._validation import by_pattern
from ..errors import InputError
from ..tolerancing.statistical.distributions import DISTRIBUTIONS, ErrorDistribution
from .spec import SpecError, StudySpec, locate

__all__ = ["K_RANGE", "MIN_RATE", "StatisticalSettings", "parse_reject_rate", "region_of",
           "statistical_of"]

K_RANGE = (0.1, 20.0)  # Δ = k σ: below 0.1 σ a tolerance is no longer a tolerance
MIN_RATE = 1e-11  # 0.01 ppb: the rate's series is certified to ~1e-13 absolute (its atol)
_RATE_UNIT = re.compile(r"(ppm|ppb|%)\s*$")


_RATE = re.compile(r"^\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*(ppm|%|ppb)?\s*$")


def parse_reject_rate(value: str | float) -> float:
    """A reject rate as a fraction: ``"1000 ppm"``, ``"0.27 %"``, ``"3.4 ppm"`` or a number.

    Examples
    --------
    >>> parse_reject_rate("1000 ppm"), parse_reject_rate("0.27 %"), parse_reject_rate(1e-6)
    (0.001, 0.0027, 1e-06)
    """
    if isinstance(value, bool):
        raise InputError(f"reject rate {value!r}: write it as '1000 ppm', '0.27 %' or a fraction")
    if isinstance(value, int | float):
        rate = float(value)
    else:
        m = _RATE.match(str(value))
        if not m:
            raise InputError(f"reject rate {value!r}: write it as '1000 ppm', '0.27 %' or a "
                             "fraction")  # fmt: skip
        unit = {None: 1.0, "%": 1e-2, "ppm": 1e-6, "ppb": 1e-9}[m.group(2)]
        rate = float(m.group(1)) * unit
    if not 0.0 < rate < 1.0:
        raise InputError(f"reject rate {value!r} must lie strictly between 0 and 1 (100 %)")
    return float(f"{rate:.12g}")  # "0.27 %" is 0.0027, not 0.0027000000000000001


@dataclass(frozen=True)
class StatisticalSettings:
    """What ``[synthesis.statistical]`` of a study file says.

    Parameters
    ----------
    reject_rate : float or str
        The target per pose: a fraction or ``"1000 ppm"``, ``"0.27 %"`` (not needed to
        validate a given table).
    distribution : {"normal", "uniform", "truncnormal"}
        The errors' distribution.
    k : float or mapping of str to float
        ``Δ = k σ``: one value, or by pattern of variable names (``{"*" = 3, "*.roll" = 2}``;
        a later pattern overrides an earlier one).
    method : {"target", "rss"}
        The reject-rate target, or the classical RSS stack-up.
    per : {"robot", "pose"}
        What the target counts: the robots that fail at one task pose or more (the
        default), or the rejects at each pose alone.
    """

    reject_rate: float | str | None = None
    distribution: str = "normal"
    k: float | Mapping[str, float] = 3.0
    method: str = "target"
    per: str = "robot"

    def __post_init__(self) -> None:
        if self.reject_rate is not None:
            object.__setattr__(self, "reject_rate", parse_reject_rate(self.reject_rate))
        if self.distribution not in DISTRIBUTIONS:
            raise InputError(f"distribution {self.distribution!r}; use one of "
                             f"{', '.join(DISTRIBUTIONS)}")  # fmt: skip
        if self.method not in ("target", "rss"):
            raise InputError(f"statistical method {self.method!r}; use 'target' or 'rss'")
        if self.per not in ("robot", "pose"):
            raise InputError(f"per = {self.per!r}; use 'robot' or 'pose'")
        if isinstance(self.k, Mapping):
            object.__setattr__(self, "k", dict(self.k))

    def __hash__(self) -> int:
        k = tuple(self.k.items()) if isinstance(self.k, dict) else self.k
        return hash((self.reject_rate, self.distribution, k, self.method, self.per))

    def distribution_for(self, names: Sequence[str]) -> ErrorDistribution:
        """The :class:`ErrorDistribution` with ``k`` resolved over the variable ``names``."""
        if not isinstance(self.k, dict):
            return ErrorDistribution(self.distribution, self.k)  # type: ignore[arg-type]
        given = by_pattern(self.k, names, "k", "varying parameter")
        chosen = {names[i]: v for i, v in given.items()}
        return ErrorDistribution(self.distribution, chosen)

    def to_dict(self) -> dict[str, object]:
        """Plain-JSON form."""
        return {"reject_rate": self.reject_rate, "distribution": self.distribution,
                "k": self.k, "method": self.method, "per": self.per}  # fmt: skip


def statistical_of(spec: StudySpec, names, path: Path, text: str):
    """The ``[synthesis.statistical]`` section as
    :class:`~mechtol.study.statistical.StatisticalSettings` (``k`` patterns checked against
    the varying parameters), or None."""
    sec = spec.synthesis.statistical
    if sec is None:
        return None

    where = locate(text, path, "synthesis", "statistical", "reject_rate")
    rate = sec.reject_rate
    if rate is not None and not (isinstance(rate, str) and _RATE_UNIT.search(rate)):
        # a bare number's unit (fraction? ppm?) would be a guess
        raise SpecError(f"{where}: synthesis.statistical.reject_rate: {rate!r} has no unit; "
                        "write the rate as '1000 ppm', '10 ppb' or '0.1 %'")  # fmt: skip
    _no_effect(sec, path, text)
    try:
        settings = StatisticalSettings(rate, sec.distribution, sec.k, sec.method, sec.per)
    except InputError as exc:
        raise SpecError(f"{where}: synthesis.statistical: {exc}") from None
    if settings.reject_rate is not None and settings.reject_rate < MIN_RATE:
        raise SpecError(f"{where}: synthesis.statistical.reject_rate: {rate!r} is below "
                        f"{MIN_RATE * 1e9:g} ppb, the smallest target mechtol takes: the rate's "
                        "series is certified to about 1e-13 absolute, below which only a "
                        "crude bound (and a needlessly small table) is left; 6 sigma is 2 "
                        "ppb")  # fmt: skip
    where = locate(text, path, "synthesis", "statistical", "k")
    ks = sec.k.values() if isinstance(sec.k, dict) else [sec.k]
    bad = [v for v in ks if not K_RANGE[0] <= v <= K_RANGE[1]]
    if bad:
        raise SpecError(f"{where}: synthesis.statistical.k: {bad[0]:g} must be in "
                        f"[{K_RANGE[0]:g}, {K_RANGE[1]:g}] (Δ = k σ; k = 3 is Cp = 1)")  # fmt: skip
    try:
        settings.distribution_for(list(names))
    except InputError as exc:
        raise SpecError(f"{where}: synthesis.statistical.{exc}") from None
    varied = isinstance(sec.k, dict) and len(set(sec.k.values())) > 1
    if sec.distribution == "truncnormal" and varied:
        raise SpecError(f"{where}: synthesis.statistical.k: a truncated normal takes one k "
                        "for every parameter (its full-model Monte Carlo draws them "
                        "alike)")  # fmt: skip
    _check_combination(spec, path, text)
    return settings


def _no_effect(sec, path: Path, text: str) -> None:
    """Keys the chosen distribution or method would ignore, refused by name."""
    given = sec.model_fields_set
    if sec.distribution == "uniform" and "k" in given:
        raise SpecError(f"{locate(text, path, 'synthesis', 'statistical', 'k')}: synthesis."
                        "statistical.k has no effect with distribution = 'uniform' (uniform on "
                        "±Δ); remove it, or use 'normal' or 'truncnormal'")  # fmt: skip
    if sec.method == "rss" and "reject_rate" in given:
        raise SpecError(f"{locate(text, path, 'synthesis', 'statistical', 'reject_rate')}: "
                        "synthesis.statistical.reject_rate has no effect with method = 'rss' "
                        "(the classical stack-up: its rate is reported, not controlled); "
                        "remove one of them")  # fmt: skip


def _check_combination(spec: StudySpec, path: Path, text: str) -> None:
    """What the statistical synthesis cannot take, refused in study-file terms."""
    if spec.accuracy.orientation_length is not None:
        raise SpecError(f"{locate(text, path, 'accuracy', 'orientation_length')}: "
                        "accuracy.orientation_length: the statistical table bounds the position "
                        "and, apart, the orientation: use accuracy.orientation_bound")  # fmt: skip
    if spec.synthesis.objective == "cost":
        raise SpecError(f"{locate(text, path, 'synthesis', 'objective')}: synthesis.objective = "
                        "'cost' is not available with [synthesis.statistical] (the table "
                        "maximises the volume)")  # fmt: skip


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
            given = "[" + ", ".join(f"{v:g}" for v in reg.ranges[i]) + "]"
            raise SpecError(f"{where}: poses.region.ranges: {given} for joint {i + 1} "
                            f"(row {i + 1}) leaves its limits {lim_text} of "
                            f"{chain.name}")  # fmt: skip
    return R
