"""Orthogonal 3R positioning manipulator (Caro et al. 2005, sec. 5.2, fig. 14; Wenger 1998).

Modified DH (Khalil-Kleinfinger) table, dimensions ``d2, r2, d3, d4``:

====  =======  ====  =====  ====
row   α        d     θ      r
====  =======  ====  =====  ====
1     0        0     θ1     0
2     -π/2     d2    θ2     r2
3     π/2      d3    θ3     0
4     0        d4    0      0     (end effector E, fixed)
====  =======  ====  =====  ====

In frame 1, with ``A = d3 + d4 cos θ3``, the end effector is
``(d2 + A cos θ2, r2 + d4 sin θ3, -A sin θ2)``; the inverse model below uses
this form.  Its Jacobian with respect to ``(d2, r2, d3)`` is eq. 15.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validation import finite_array, finite_vector, positive_scalar
from ..errors import InputError, UnreachableTargetError
from ..kinematics.chains import Chain, MDHRow
from ..kinematics.mechanism import ChainMechanism
from ..model import Poses

__all__ = [
    "orthogonal_3r",
    "orthogonal_3r_chain",
    "orthogonal_3r_inverse",
    "orthogonal_3r_postures",
]


def orthogonal_3r_chain(d2: float, r2: float, d3: float, d4: float) -> Chain:
    """The MDH chain of the orthogonal 3R manipulator."""
    return Chain.from_mdh(
        (
            MDHRow("1"),
            MDHRow("2", alpha=-np.pi / 2, d=d2, r=r2),
            MDHRow("3", alpha=np.pi / 2, d=d3),
            MDHRow("4", d=d4, kind="fixed"),
        ),
        name="orthogonal 3R",
    )


def _theta3_candidates(dims: NDArray, rho2: float, z: float) -> list[float]:
    """Real roots θ3 of the inverse model's quartic (plus θ3 = π, where t = tan(θ3/2) is ∞).

    With ``X = d2 + A cos θ2`` and ``(X - d2)² + z² = A²``, ``2 d2 X = R`` where
    ``R = K - 2 d4 (r2 sin θ3 + d3 cos θ3)`` and ``K = ρ² + z² + d2² - r2² - d3² - d4²``
    (linear in cos θ3, sin θ3); with ``X² = ρ² - Y²``, ``Y = r2 + d4 sin θ3``, this gives
    ``R² = 4 d2² (ρ² - Y²)``: a quartic in ``t = tan(θ3/2)``.  When ``d2 = 0`` the
    condition is ``R = 0`` (a quadratic in ``t``).
    """
    d2, r2, d3, d4 = dims
    K = rho2 + z * z + d2 * d2 - r2 * r2 - d3 * d3 - d4 * d4
    R = np.array([K + 2 * d3 * d4, -4 * d4 * r2, K - 2 * d3 * d4])  # R (1 + t²), powers t², t, 1
    if abs(d2) < 1e-12 * max(1.0, np.sqrt(rho2 + z * z)):
        poly = R
    else:
        Y = np.array([r2, 2 * d4, r2])  # Y (1 + t²)
        poly = np.polysub(
            np.polymul(R, R),
            4 * d2 * d2 * np.polysub(rho2 * np.array([1.0, 0, 2, 0, 1]), np.polymul(Y, Y)),
        )
    nz = np.flatnonzero(np.abs(poly) > 1e-14 * np.abs(poly).max()) if np.any(poly) else []
    roots = np.roots(poly[nz[0] :]) if len(nz) and nz[0] < len(poly) - 1 else np.array([])
    scale = max(1.0, float(np.max(np.abs(roots)))) if roots.size else 1.0
    real = roots[np.abs(roots.imag) <= 1e-6 * scale].real  # near-double roots at tangency
    return [float(2 * np.arctan(t)) for t in real] + [float(np.pi)]


def _solutions(dims: NDArray, point: NDArray) -> list[tuple[float, float, float]]:
    d2, r2, d3, d4 = dims
    x, y, z = point
    rho2 = x * x + y * y
    K = rho2 + z * z + d2 * d2 - r2 * r2 - d3 * d3 - d4 * d4
    found: list[tuple[float, float, float]] = []
    for t3 in _theta3_candidates(dims, rho2, z):
        A = d3 + d4 * np.cos(t3)
        Y = r2 + d4 * np.sin(t3)
        if abs(A) < 1e-14:
            continue
        if abs(d2) > 1e-12:
            xs = [(K - 2 * d4 * (r2 * np.sin(t3) + d3 * np.cos(t3))) / (2 * d2)]  # 2 d2 X = R
        else:
            h = np.sqrt(max(rho2 - Y * Y, 0.0))
            xs = [h, -h]
        for X in xs:
            t2 = np.arctan2(-z / A, (X - d2) / A)
            t1 = np.arctan2(y, x) - np.arctan2(Y, X)
            found.append(tuple(float(np.angle(np.exp(1j * a))) for a in (t1, t2, t3)))
    return found


def _quartics(dims: NDArray, rho2: NDArray, z: NDArray) -> NDArray | None:
    """The quartic of :func:`_theta3_candidates` at every point, shape ``(points, 5)``; None
    where one of them needs that function's special cases (d2 ≈ 0, a vanishing leading or
    constant coefficient).  The same operations, so the same coefficients to the bit."""
    d2, r2, d3, d4 = dims
    if abs(d2) <= 1e-12 * max(1.0, float(np.sqrt(np.max(rho2 + z * z)))):
        return None
    K = rho2 + z * z + d2 * d2 - r2 * r2 - d3 * d3 - d4 * d4
    Y = np.array([r2, 2 * d4, r2])
    YY = 4 * d2 * d2 * (rho2[:, None] * np.array([1.0, 0, 2, 0, 1]) - np.convolve(Y, Y))
    polys = []
    for k in K:
        R = np.array([k + 2 * d3 * d4, -4 * d4 * r2, k - 2 * d3 * d4])
        if R[0] == 0:
            return None
        polys.append(np.convolve(R, R))
    poly = np.array(polys) - YY
    big = np.abs(poly) > 1e-14 * np.abs(poly).max(axis=1, keepdims=True)
    return poly if big[:, 0].all() and np.all(poly[:, -1] != 0) else None


def _theta3_batch(dims: NDArray, points: NDArray) -> list[NDArray] | None:
    """:func:`_theta3_candidates` at every point, the companion matrices' eigenvalues in one
    call (the same LAPACK routine on the same matrices: the same roots)."""
    x, y, z = points.T
    poly = _quartics(dims, x * x + y * y, z)
    if poly is None:
        return None
    A = np.zeros((len(poly), 4, 4))
    A[:, 1:, :3] = np.eye(3)
    A[:, 0, :] = -poly[:, 1:] / poly[:, :1]
    roots = np.linalg.eigvals(A)
    out = []
    for r in roots:
        scale = max(1.0, float(np.max(np.abs(r))))
        real = r[np.abs(r.imag) <= 1e-6 * scale].real
        out.append(np.append(2 * np.arctan(real), np.pi))
    return out


def _solutions_batch(dims: NDArray, points: NDArray) -> list[NDArray]:
    """:func:`_solutions` at every point (vectorised over the candidates of each point)."""
    t3s = _theta3_batch(dims, points)
    if t3s is None:
        return [np.array(_solutions(dims, p)).reshape(-1, 3) for p in points]
    d2, r2, d3, d4 = dims
    out = []
    for (x, y, z), t3 in zip(points, t3s):
        rho2 = x * x + y * y
        K = rho2 + z * z + d2 * d2 - r2 * r2 - d3 * d3 - d4 * d4
        c3, s3 = np.cos(t3), np.sin(t3)
        A = d3 + d4 * c3
        ok = np.abs(A) >= 1e-14
        t3, c3, s3, A = t3[ok], c3[ok], s3[ok], A[ok]
        X = (K - 2 * d4 * (r2 * s3 + d3 * c3)) / (2 * d2)
        t2 = np.arctan2(-z / A, (X - d2) / A)
        t1 = np.arctan2(y, x) - np.arctan2(r2 + d4 * s3, X)
        out.append(np.angle(np.exp(1j * np.stack([t1, t2, t3], axis=1))))
    return out


def _polish(
    q: NDArray, chain: Chain, target: NDArray, scale: NDArray, steps: int = 4
) -> tuple[NDArray, NDArray]:
    """Gauss-Newton steps on the forward model: roots from the quartic lose digits near
    double roots (θ2 = ±π/2, where the two cos θ2 branches meet).  Row ``i`` of ``q`` aims
    at ``target[i]`` (one batch for every point: each row's steps are its own).  Returns
    ``q`` and its residual norms."""
    for _ in range(steps):
        r = chain.forward(q) - target
        e = np.linalg.norm(r, axis=1)
        todo = (e > 1e-12 * scale) & (e < 1e-3 * scale)  # far ones are spurious roots
        if not todo.any():
            return q, e
        Jp = np.linalg.pinv(chain.kinematic_jacobian(q[todo]))
        q = q.copy()
        q[todo] -= np.einsum("kij,kj->ki", Jp, r[todo])
    return q, np.linalg.norm(chain.forward(q) - target, axis=1)


def _distinct(cand: NDArray) -> NDArray:
    """The candidates more than 1e-7 apart (greedy, first kept), sorted by θ3 then θ2."""
    diff = np.max(np.abs(np.angle(np.exp(1j * (cand[:, None] - cand[None])))), axis=-1)
    kept: list[int] = []
    for i in range(len(cand)):
        if all(diff[i, j] > 1e-7 for j in kept):
            kept.append(i)
    out = [cand[i] for i in kept]
    out.sort(key=lambda s: (round(float(s[2]), 9), round(float(s[1]), 9)))
    return np.array(out).reshape(-1, 3)


def _inverse_points(dims: NDArray, points: NDArray) -> list[NDArray]:
    """The verified, distinct solutions at each point: the candidates of every point are
    polished and checked in one batch of forward-model calls (the calls dominate)."""
    chain = orthogonal_3r_chain(*dims)
    sols = _solutions_batch(dims, points)
    counts = [len(s) for s in sols]
    if not any(counts):
        return [np.zeros((0, 3)) for _ in points]
    which = np.repeat(np.arange(len(points)), counts)
    scale = np.array([max(1.0, float(np.linalg.norm(p))) for p in points])[which]
    cand, err = _polish(np.concatenate(sols), chain, points[which], scale)
    keep = err <= 1e-8 * scale
    return [_distinct(cand[keep & (which == i)]) for i in range(len(points))]


def orthogonal_3r_inverse(
    d2: float,
    r2: float,
    d3: float,
    d4: float,
    point: ArrayLike,
    *,
    index: int = 0,
    measure_distance: bool = True,
) -> NDArray:
    """Every inverse-kinematic solution ``(θ1, θ2, θ3)`` reaching ``point``, shape ``(m, 3)``.

    Solutions come from the real roots of a quartic in ``tan(θ3/2)`` (both
    branches of ``cos θ2`` for each), are verified by the forward model (residual
    below 1e-8 of the reach) and sorted by ``θ3`` then ``θ2``.

    Where ``d3 + d4 cos θ3 = 0`` the end effector lies on the axis of joint 2 and ``θ2`` is
    arbitrary (a continuum of solutions, a singular posture): such roots are not returned.

    ``index`` is the target's position in its list (for the error message);
    ``measure_distance=False`` skips the search for the distance to the
    workspace (NaN in the error), for optimisers that only need to know.

    Raises
    ------
    UnreachableTargetError
        If no solution exists, with the distance from the point to the workspace.
    """
    dims = np.array([d2, r2, d3, d4], dtype=float)
    finite_vector(dims, "dimensions (d2, r2, d3, d4)")
    pt = finite_vector(point, "target point", 3)
    sols = _inverse_points(dims, pt[None])[0]
    if sols.shape[0] == 0:
        dist = orthogonal_3r_chain(*dims).reach_distance(pt) if measure_distance else np.nan
        raise UnreachableTargetError(index, tuple(pt), dist, "orthogonal 3R")
    return sols


def orthogonal_3r_postures(
    d2: float, r2: float, d3: float, d4: float, points: ArrayLike
) -> list[NDArray]:
    """:func:`orthogonal_3r_inverse` at every point at once (the same solutions, faster):
    a list of ``(m_i, 3)`` arrays.

    Raises
    ------
    UnreachableTargetError
        For the first point without a solution (distance NaN: not searched).
    """
    dims = np.array([d2, r2, d3, d4], dtype=float)
    finite_vector(dims, "dimensions (d2, r2, d3, d4)")
    pts = finite_array(np.atleast_2d(np.asarray(points, dtype=float)), "target points", 2)
    if pts.shape[1] != 3:
        raise InputError(f"3R targets need 3 coordinates each, got shape {pts.shape}")
    sols = _inverse_points(dims, pts)
    for i, S in enumerate(sols):
        if S.shape[0] == 0:
            raise UnreachableTargetError(i, tuple(pts[i]), np.nan, "orthogonal 3R")
    return sols


def orthogonal_3r(
    d2: float,
    r2: float,
    d3: float,
    d4: float,
    targets: ArrayLike,
    *,
    postures: Sequence[int] | None = None,
    labels: Sequence[str] = (),
) -> ChainMechanism:
    """The orthogonal 3R posed at each target (design variables ``d2, r2, d3``).

    Parameters
    ----------
    d2, r2, d3, d4 : float
        Dimensions (m).
    targets : array_like, shape (k, 3)
        Target points.
    postures : sequence of int, optional
        Which inverse-kinematic solution to use at each target (index into
        :func:`orthogonal_3r_inverse`'s list); the first by default.
    """
    d4 = positive_scalar(d4, "d4")
    pts = finite_array(np.atleast_2d(np.asarray(targets, dtype=float)), "targets", 2)
    if pts.shape[1] != 3:
        raise InputError(f"3R targets need 3 coordinates each, got shape {pts.shape}")
    choice = list(postures) if postures is not None else [0] * len(pts)
    if len(choice) != len(pts):
        raise InputError(f"{len(choice)} postures given for {len(pts)} targets")
    q = []
    for i, (pt, c) in enumerate(zip(pts, choice)):
        sols = orthogonal_3r_inverse(d2, r2, d3, d4, pt, index=i)
        if not 0 <= c < len(sols):
            raise InputError(f"target {i + 1} has {len(sols)} postures; posture {c} does not exist")
        q.append(sols[c])
    return ChainMechanism(
        orthogonal_3r_chain(d2, r2, d3, d4),
        {"d2": "d2", "r2": "r2", "d3": "d3"},
        Poses(np.array(q), tuple(labels), ("theta1", "theta2", "theta3")),
    )
