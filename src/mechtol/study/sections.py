"""Study-file sections beyond the worst-case table: the region of poses to certify
(``[poses] region``) and the statistical target (``[synthesis.statistical]``), read into SI
values with ``file:line: key`` errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from .spec import SpecError, StudySpec, locate

__all__ = ["region_of", "statistical_of"]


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
    if sec.reject_rate is not None and not isinstance(sec.reject_rate, str):  # a bare
        # number's unit (fraction? ppm?) would be a guess
        raise SpecError(f"{where}: synthesis.statistical.reject_rate: {sec.reject_rate!r} has "
                        "no unit; write the rate as '1000 ppm' or '0.1 %'")  # fmt: skip
    try:
        settings = StatisticalSettings(sec.reject_rate, sec.distribution, sec.k, sec.method)
    except InputError as exc:
        raise SpecError(f"{where}: synthesis.statistical: {exc}") from None
    where = locate(text, path, "synthesis", "statistical", "k")
    ks = sec.k.values() if isinstance(sec.k, dict) else [sec.k]
    bad = [v for v in ks if not 0 < v <= 20]
    if bad:
        raise SpecError(f"{where}: synthesis.statistical.k: {bad[0]:g} must be in (0, 20] "
                        "(Δ = k σ; k = 3 is Cp = 1)")  # fmt: skip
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
            raise SpecError(f"{where}: poses.region.ranges row {i} ({reg.ranges[i]}) leaves the "
                            f"limits {lim_text} of joint {i + 1} of {chain.name}")  # fmt: skip
    return R
