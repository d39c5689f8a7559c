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
from scipy.optimize import brentq, minimize

from .._validation import finite_array, finite_vector, positive_scalar
from ..errors import InputError, UnreachableTargetError
from ..model import Poses
from ..serial import ChainMechanism, MDHRow, SerialChain

__all__ = ["orthogonal_3r", "orthogonal_3r_chain", "orthogonal_3r_inverse"]

_SCAN = 2001  # θ3 samples per branch: brackets every root of the univariate residual


def orthogonal_3r_chain(d2: float, r2: float, d3: float, d4: float) -> SerialChain:
    """The MDH chain of the orthogonal 3R manipulator."""
    return SerialChain(
        (
            MDHRow("1"),
            MDHRow("2", alpha=-np.pi / 2, d=d2, r=r2),
            MDHRow("3", alpha=np.pi / 2, d=d3),
            MDHRow("4", d=d4, kind="fixed"),
        ),
        name="orthogonal 3R",
    )


def _residual(t3: NDArray, sign: int, dims: NDArray, rho2: float, z: float) -> NDArray:
    d2, r2, d3, d4 = dims
    A = d3 + d4 * np.cos(t3)
    root = np.sqrt(np.clip(A**2 - z**2, 0.0, None))
    return (d2 + sign * root) ** 2 + (r2 + d4 * np.sin(t3)) ** 2 - rho2


def _theta3_roots(dims: NDArray, rho2: float, z: float, sign: int) -> list[float]:
    d3, d4 = dims[2], dims[3]
    t = np.linspace(-np.pi, np.pi, _SCAN)
    valid = (d3 + d4 * np.cos(t)) ** 2 >= z**2
    g = _residual(t, sign, dims, rho2, z)
    ok = valid[:-1] & valid[1:]
    exact = np.flatnonzero(ok & (g[:-1] == 0.0))
    change = np.flatnonzero(ok & (g[:-1] * g[1:] < 0.0))
    roots = [float(t[i]) for i in exact]
    roots += [
        brentq(_residual, t[i], t[i + 1], args=(sign, dims, rho2, z), xtol=1e-15) for i in change
    ]
    return roots


def _solutions(dims: NDArray, point: NDArray) -> list[tuple[float, float, float]]:
    d2, r2, d3, d4 = dims
    x, y, z = point
    rho2 = x * x + y * y
    found: list[tuple[float, float, float]] = []
    for sign in (1, -1):
        for t3 in _theta3_roots(dims, rho2, z, sign):
            A = d3 + d4 * np.cos(t3)
            if abs(A) < 1e-14:
                continue
            s2 = -z / A
            c2 = sign * np.sqrt(max(A * A - z * z, 0.0)) / A
            t2 = np.arctan2(s2, c2)
            X, Y = d2 + c2 * A, r2 + d4 * np.sin(t3)
            t1 = np.arctan2(y, x) - np.arctan2(Y, X)
            found.append(tuple(float(np.angle(np.exp(1j * a))) for a in (t1, t2, t3)))
    return found


def _dedupe(sols: list[tuple[float, float, float]], chain: SerialChain, point: NDArray) -> NDArray:
    if not sols:
        return np.zeros((0, 3))
    cand = np.array(sols)
    err = np.linalg.norm(chain.forward(cand) - point, axis=1)
    cand = cand[err <= 1e-8 * max(1.0, float(np.linalg.norm(point)))]
    out: list[NDArray] = []
    for s in cand:
        if all(np.max(np.abs(np.angle(np.exp(1j * (s - o))))) > 1e-7 for o in out):
            out.append(s)
    out.sort(key=lambda s: (round(float(s[2]), 9), round(float(s[1]), 9)))
    return np.array(out).reshape(-1, 3)


def _distance_outside(chain: SerialChain, point: NDArray) -> float:
    """Smallest distance from ``point`` to the workspace, by multi-start local search."""
    rng = np.random.default_rng(0)
    best = np.inf
    for q0 in rng.uniform(-np.pi, np.pi, size=(24, 3)):
        res = minimize(lambda q: float(np.sum((chain.forward([q])[0] - point) ** 2)), q0)
        best = min(best, float(res.fun))
    return float(np.sqrt(best))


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

    Solutions are found by bracketing every root of a univariate residual in
    ``θ3`` on both branches of ``cos θ2`` and are verified by the forward model;
    they are sorted by ``θ3`` then ``θ2``.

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
    chain = orthogonal_3r_chain(*dims)
    sols = _dedupe(_solutions(dims, pt), chain, pt)
    if sols.shape[0] == 0:
        dist = _distance_outside(chain, pt) if measure_distance else np.nan
        raise UnreachableTargetError(index, tuple(pt), dist, "orthogonal 3R")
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
