"""Study-file sections beyond the worst-case table: the region of poses to certify
(``[poses] region``) and the statistical target (``[synthesis.statistical]``), read into SI
values with ``file:line: key`` errors."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from .spec import SpecError, StudySpec, locate

__all__ = ["K_RANGE", "MIN_RATE", "region_of", "statistical_of"]

K_RANGE = (0.1, 20.0)  # Δ = k σ: below 0.1 σ a tolerance is no longer a tolerance
MIN_RATE = 1e-11  # 0.01 ppb: the rate's series is certified to ~1e-13 absolute (its atol)
_RATE_UNIT = re.compile(r"(ppm|ppb|%)\s*$")


def statistical_of(spec: StudySpec, names, path: Path, text: str):
    """The ``[synthesis.statistical]`` section as
    :class:`~mechtol.study.statistical.StatisticalSettings` (``k`` patterns checked against
    the varying parameters), or None."""
    sec = spec.synthesis.statistical
    if sec is None:
        return None
    from ..errors import InputError
    from .statistical import StatisticalSettings

    where = locate(text, path, "synthesis", "statistical", "reject_rate")
    rate = sec.reject_rate
    if rate is not None and not (isinstance(rate, str) and _RATE_UNIT.search(rate)):
        # a bare number's unit (fraction? ppm?) would be a guess
        raise SpecError(f"{where}: synthesis.statistical.reject_rate: {rate!r} has no unit; "
                        "write the rate as '1000 ppm', '10 ppb' or '0.1 %'")  # fmt: skip
    _no_effect(sec, path, text)
    try:
        settings = StatisticalSettings(rate, sec.distribution, sec.k, sec.method)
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
