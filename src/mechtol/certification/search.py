"""``search_worst``: the worst full-model error found by dense sampling and local
maximisation — a lower bound of what :func:`~mechtol.certification.certify` bounds from
above, computed without its enclosures (the check of its tightness)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..kinematics.mechanism import ChainMechanism
from ..model import Poses
from ..tolerancing.problem import ToleranceProblem
from .region import Region

__all__ = ["WorstFound", "search_worst"]


@dataclass(frozen=True)
class WorstFound:
    """The largest full-model error found (m), where and with which corner."""

    error: float
    pose: NDArray[np.float64]
    corner: NDArray[np.int8]


def _errors(mech: ChainMechanism, d: NDArray, Q: NDArray, S: NDArray) -> NDArray:
    """Full-model error of corner ``S[k]`` at pose ``Q[k]`` (the mechanism's own model)."""
    x0 = np.array([v.nominal for v in mech.variables])
    f0 = mech.performance_paired(np.tile(x0, (len(Q), 1)), np.zeros(0), Q)
    f1 = mech.performance_paired(x0 + S * d, np.zeros(0), Q)
    return np.linalg.norm(f1 - f0, axis=1)


def search_worst(
    mechanism: ChainMechanism,
    tolerances: ArrayLike,
    region: Region,
    *,
    samples: int = 20_000,
    starts: int = 16,
    rng: np.random.Generator | int | None = 0,
) -> WorstFound:
    """Dense sampling of ``region``, the exact linear worst corner at each pose (both signs
    with the full model), then local maximisation over the poses (L-BFGS-B in the box) and
    one-sign flips of the corner from the ``starts`` best.

    Examples
    --------
    >>> from mechtol import ChainMechanism, Poses
    >>> from mechtol.kinematics.chains import Chain, DHRow
    >>> arm = ChainMechanism(Chain.from_dh([DHRow(a=0.5), DHRow(a=0.3)]),
    ...                      {"a1": "a1", "a2": "a2"}, Poses([[0.0, 0.0]]), axes="xy")
    >>> w = search_worst(arm, [5e-6, 5e-6], Region.of([[0, 90], [20, 120]], angle_unit="deg"))
    >>> round(w.error * 1e6, 4)  # 5 µm · √(2 + 2 cos 20°)
    9.8481
    """
    from scipy.optimize import minimize

    d = np.asarray(getattr(tolerances, "tolerances", tolerances), dtype=float)
    Q = np.vstack([region.center, region.lo, region.hi, region.sample(samples, rng)])
    problem = ToleranceProblem.of(mechanism.with_poses(Poses(Q)), 1.0)
    _, S = problem.worst_corners(d)
    e = np.maximum(_errors(mechanism, d, Q, S), _errors(mechanism, d, Q, -S))
    S = np.where((_errors(mechanism, d, Q, S) >= e)[:, None], S, -S)
    best = WorstFound(float(e.max()), Q[np.argmax(e)], S[np.argmax(e)])
    bounds = list(zip(region.lo, region.hi))
    for k in np.argsort(-e)[:starts]:
        q, s = Q[k], S[k].copy()
        for _ in range(2):  # poses for the corner, then the corner at the pose
            res = minimize(lambda x, s=s: -_errors(mechanism, d, x[None], s[None])[0], q,
                           method="L-BFGS-B", bounds=bounds)  # fmt: skip
            q = np.clip(res.x, region.lo, region.hi)
            s = _flip(mechanism, d, q, s)
        err = float(_errors(mechanism, d, q[None], s[None])[0])
        if err > best.error:
            best = WorstFound(err, q, s)
    return best


def _flip(mech: ChainMechanism, d: NDArray, q: NDArray, s: NDArray) -> NDArray:
    """One-sign flips of the corner while the full-model error grows."""
    cur = float(_errors(mech, d, q[None], s[None])[0])
    while True:
        trial = np.tile(s, (len(s), 1))
        trial[np.arange(len(s)), np.arange(len(s))] *= -1
        e = _errors(mech, d, np.tile(q, (len(s), 1)), trial)
        if e.max() <= cur:
            return s
        s, cur = trial[np.argmax(e)], float(e.max())
