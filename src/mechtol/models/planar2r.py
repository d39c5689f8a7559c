"""Planar 2R manipulator with link lengths ``l1``, ``l2`` (Caro et al. 2005, sec. 5.1, fig. 9).

Modified DH table: joint 1 at the base, joint 2 at distance ``l1`` along ``x1``,
end effector E at ``l2`` along ``x2`` (a fixed tool row).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validation import finite_array, positive_scalar
from ..errors import InputError, UnreachableTargetError
from ..kernels import stacked_robustness_indices
from ..kinematics.chains import Chain, MDHRow
from ..kinematics.mechanism import ChainMechanism
from ..model import Poses

_REACH_RTOL = 1e-12  # targets this close (relative to l1 + l2) to the annulus count as reached

__all__ = [
    "planar_2r",
    "planar_2r_chain",
    "planar_2r_condition",
    "planar_2r_inverse",
    "planar_2r_reach_margin",
    "planar_2r_ri2",
]


def planar_2r_chain(l1: float, l2: float) -> Chain:
    """The MDH chain of a planar 2R arm."""
    return Chain.from_mdh(
        (MDHRow("1"), MDHRow("2", d=l1), MDHRow("E", d=l2, kind="fixed")), name="planar 2R"
    )


def _targets(targets: ArrayLike) -> NDArray:
    pts = finite_array(np.atleast_2d(np.asarray(targets, dtype=float)), "targets", 2)
    if pts.shape[1] != 2:
        raise InputError(f"planar targets need 2 coordinates each, got shape {pts.shape}")
    return pts


def planar_2r_reach_margin(l1: ArrayLike, l2: ArrayLike, targets: ArrayLike) -> NDArray:
    """Signed reach margin of each target (≥ 0 when reachable), broadcast over designs.

    The workspace is the annulus ``|l1 - l2| ≤ ρ ≤ l1 + l2``; the margin is the
    distance from ``ρ`` to the nearer circle, negative outside.  Shape
    ``(..., k)`` for ``l1``, ``l2`` of shape ``(...)``.
    """
    rho = np.hypot(*_targets(targets).T)
    a = np.asarray(l1, dtype=float)[..., None]
    b = np.asarray(l2, dtype=float)[..., None]
    return np.minimum(rho - np.abs(a - b), a + b - rho)


def planar_2r_inverse(l1: ArrayLike, l2: ArrayLike, targets: ArrayLike, elbow: int = 1) -> NDArray:
    """Joint angles reaching each target, broadcast over designs, shape ``(..., k, 2)``.

    Parameters
    ----------
    l1, l2 : array_like
        Link lengths (one design, or arrays of designs).
    targets : array_like, shape (k, 2)
        Target points.
    elbow : {1, -1}
        Sign of ``θ2`` (the two postures of the 2R arm).

    Raises
    ------
    UnreachableTargetError
        For a single design, naming the first unreachable point and its distance
        outside the annulus.  Arrays of designs give NaN instead.
    """
    if elbow not in (1, -1):
        raise InputError(f"elbow must be 1 or -1 (the two postures), got {elbow!r}")
    pts = _targets(targets)
    a = np.asarray(l1, dtype=float)[..., None]
    b = np.asarray(l2, dtype=float)[..., None]
    x, y = pts[:, 0], pts[:, 1]
    c2 = (x**2 + y**2 - a**2 - b**2) / (2 * a * b)
    margin = planar_2r_reach_margin(l1, l2, pts)
    slack = _REACH_RTOL * (a + b)  # one relative tolerance for single and batched designs
    if np.ndim(l1) == 0 and np.ndim(l2) == 0 and np.any(margin < -slack):
        i = int(np.argmin(margin))
        raise UnreachableTargetError(i, tuple(pts[i]), -float(margin[i]), "planar 2R annulus")
    with np.errstate(invalid="ignore"):
        t2 = elbow * np.arccos(np.clip(c2, -1.0, 1.0))
    t2 = np.where(margin < -slack, np.nan, t2)
    t1 = np.arctan2(y, x) - np.arctan2(b * np.sin(t2), a + b * np.cos(t2))
    return np.stack([t1, t2], axis=-1)


def planar_2r(
    l1: float, l2: float, targets: ArrayLike, *, elbow: int = 1, labels: Sequence[str] = ()
) -> ChainMechanism:
    """A planar 2R arm posed, by inverse kinematics, at each target point.

    Design variables ``l1`` and ``l2`` (m); performances ``Ex``, ``Ey`` (eq. 8).

    Raises
    ------
    UnreachableTargetError
        If a target lies outside the annulus of the arm.
    """
    a, b = positive_scalar(l1, "l1"), positive_scalar(l2, "l2")
    q = planar_2r_inverse(a, b, targets, elbow)
    return ChainMechanism(
        planar_2r_chain(a, b),
        {"l1": "d2", "l2": "dE"},
        Poses(q, tuple(labels), ("theta1", "theta2")),
        axes="xy",
    )


def planar_2r_ri2(designs: ArrayLike, targets: ArrayLike, elbow: int = 1) -> NDArray:
    """Global RI2 (Caro 2005, eq. 10) of many designs ``(l1, l2)`` posed at the targets: one
    chain call for designs × poses and one batched SVD; NaN where a target is out of reach.

    Examples
    --------
    >>> planar_2r_ri2([[5.61, 3.97], [20.0, 1.0]], [(1, 5), (2, 7), (3, 7), (4, 6)]).round(4)
    array([2.0004,    nan])
    """
    X = np.atleast_2d(np.asarray(designs, dtype=float))
    pts = _targets(targets)
    q = planar_2r_inverse(X[:, 0], X[:, 1], pts, elbow)  # (m, k, 2)
    ok = np.all(np.isfinite(q), axis=(1, 2))
    out = np.full(len(X), np.nan)
    if ok.any():
        m, k = int(ok.sum()), len(pts)
        chain = planar_2r_chain(1.0, 1.0)
        per_pose = {"d2": np.repeat(X[ok, 0], k), "dE": np.repeat(X[ok, 1], k)}
        J = chain.parameter_jacobian(q[ok].reshape(m * k, 2), ["d2", "dE"], per_pose)
        out[ok] = stacked_robustness_indices(J[:, :2, :].reshape(m, k, 2, 2))[1]
    return out


def planar_2r_condition(l1: ArrayLike, l2: ArrayLike, c2: ArrayLike) -> NDArray:
    """Condition number of the 2R kinematic Jacobian at ``cos θ2 = c2`` (closed form).

    ``‖J‖_F² = l1² + 2 l2² + 2 l1 l2 c2`` and ``|det J| = l1 l2 |sin θ2|``, so
    ``κ + 1/κ = ‖J‖_F² / |det J|``.
    """
    a, b, c = (np.asarray(v, dtype=float) for v in (l1, l2, c2))
    f = (a * a + 2 * b * b + 2 * a * b * c) / (a * b * np.sqrt(1 - c * c))
    return (f + np.sqrt(f * f - 4)) / 2

