"""The share of failing robots when it is rare: importance sampling of the union of the poses.

Below ~100 ppm a plain Monte Carlo of 10⁶ robots sees ~100 failures (±20 %).  For normal
errors each (pose, block) event ``E_j = {‖N_j δ‖ > 1}`` has an exactly computed probability
``p_j ∈ [lo_j, hi_j]`` (Ruben's series), and ``δ`` can be drawn *given* ``E_j`` exactly: the
block's error ``y = N_j δ`` is Gaussian with covariance ``S_j = V Λ Vᵀ``; in ``y = V √Λ w``
the event is ``Σ λ_i w_i² > 1``, so ``w = ρ u`` with the direction ``u`` drawn with density
``∝ P(χ²_r > a(u))``, ``a(u) = 1 / Σ λ_i u_i²`` (uniform proposals accepted with probability
``P(χ²_r > a(u)) / P(χ²_r > 1/λ_max)``), then ``ρ²`` from ``χ²_r`` above ``a(u)``; the rest of
``δ`` follows from its Gaussian conditional given ``y``.

Robots drawn from the mixture ``q = Σ α_j P(· | E_j)`` (``α_j ∝ hi_j``) weigh
``w(δ) = 1 / Σ_j α_j 1[δ ∈ E_j] / p_j``, which lies in ``[R/K, R]`` (``R = Σ hi_j``,
``K`` events): the mean of the weights is the share of robots in the union (Owen, Maximov &
Chertkov, "Importance sampling the union of rare events", 2019), and, the weights being
bounded, Hoeffding's inequality gives an interval that holds exactly, not asymptotically.
The ``p_j`` enter through their certified bounds: the interval is that of the lower weights'
mean minus the Hoeffding radius to the upper weights' mean plus it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.stats import chi2

from ..problem import ToleranceProblem
from .distributions import ErrorDistribution
from .rate import block_rates, block_rows, eigenvalues

__all__ = ["RareRate", "rare_robot_rate"]

SAMPLES = 200_000  # ±0.3 % of the union bound (95 %)


@dataclass(frozen=True)
class RareRate:
    """The importance-sampling estimate of the share of robots failing at one pose or more.

    Attributes
    ----------
    estimate : float
        The mean weight (the ``p_j`` at the middle of their bounds).
    interval : tuple of float
        Its 95 % interval (Hoeffding, exact for bounded weights).
    samples : int
        Robots drawn from the mixture.
    union : float
        ``R = Σ_j hi_j``, the union bound (the weights' range).
    """

    estimate: float
    interval: tuple[float, float]
    samples: int
    union: float


def _events(problem: ToleranceProblem, d: NDArray, dist: ErrorDistribution):
    """Every (pose, block) with a rate above 0: its rows, pose, and rate bounds."""
    M = problem.normalized
    var = dist.variance(d, list(problem.names))
    out = []
    for rows in block_rows(problem):
        lo, hi = block_rates(eigenvalues(M[:, rows, :], var), "normal")
        for k in np.flatnonzero(hi > 0):
            out.append((rows, int(k), float(lo[k]), float(hi[k])))
    return out, var


MIN_ACCEPTANCE = 0.01  # the direction draws' least acceptance (blocks of 4+ rows fall below)


def _acceptance(M: NDArray, events, var: NDArray) -> float:
    """The least acceptance of the direction draws over the events: ``p_j`` (its upper
    bound) over ``P(χ²_r > 1/λmax)``, the proposals' envelope."""
    worst = 1.0
    for rows, k, _, hi in events:
        N = M[k][rows]
        lam = np.linalg.eigvalsh((N * var) @ N.T)
        r = int(np.sum(lam > lam.max() * 1e-12))
        envelope = chi2.sf(1.0 / lam.max(), r)
        worst = min(worst, hi / envelope if envelope > 0 else 0.0)
    return worst


def _conditional(N: NDArray, var: NDArray, n: int, gen) -> NDArray:
    """``n`` draws of ``δ ~ N(0, diag var)`` given ``‖N δ‖ > 1`` (module docstring)."""
    S = (N * var) @ N.T
    lam, V = np.linalg.eigh(S)
    keep = lam > lam.max() * 1e-12
    lam, V = lam[keep], V[:, keep]
    r = lam.size
    floor = chi2.sf(1.0 / lam.max(), r)
    W = np.empty((0, r))
    while len(W) < n:  # directions by rejection: density ∝ P(χ²_r > a(u))
        u = gen.standard_normal((max(2 * (n - len(W)), 1024), r))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        a = 1.0 / ((u * u) @ lam)
        tail = chi2.sf(a, r)
        ok = gen.random(len(u)) * floor < tail
        rho2 = chi2.isf(gen.random(int(ok.sum())) * tail[ok], r)
        rho2 = np.maximum(rho2, a[ok])  # the tail's inverse, never below its start
        W = np.vstack([W, u[ok] * np.sqrt(rho2)[:, None]])
    y = W[:n] * np.sqrt(lam) @ V.T  # (n, rows)
    x0 = gen.standard_normal((n, len(var))) * np.sqrt(var)
    gain = (var[:, None] * N.T) @ (V / lam) @ V.T  # Σ Nᵀ S⁺: (l, rows)
    return x0 + (y - x0 @ N.T) @ gain.T


def _inside(X: NDArray, M: NDArray, events, rows_at_once: int = 8192) -> NDArray:
    """``(n, events)``: which events each robot's deviations ``X`` fall in (the events of
    one block's rows at once, component-major products as in :mod:`.sample`)."""
    inside = np.zeros((len(X), len(events)), bool)
    by_rows: dict[tuple[int, ...], list[tuple[int, int]]] = {}
    for j, (rows, k, _, _) in enumerate(events):
        by_rows.setdefault(tuple(rows.tolist()), []).append((j, k))
    for rows, members in by_rows.items():
        cols = np.array([j for j, _ in members])
        poses = np.array([k for _, k in members])
        N = M[poses][:, list(rows), :]  # (events, r, l)
        F = N.transpose(1, 0, 2).reshape(-1, N.shape[2]).T.copy()  # (l, r · events)
        m = len(poses)
        for i in range(0, len(X), rows_at_once):
            E = X[i : i + rows_at_once] @ F
            e = np.square(E[:, :m])
            for c in range(1, len(rows)):
                e += np.square(E[:, c * m : (c + 1) * m])
            inside[i : i + rows_at_once, cols] = e > 1.0
    return inside


def rare_robot_rate(
    problem: ToleranceProblem,
    tolerances,
    distribution: ErrorDistribution,
    *,
    samples: int = SAMPLES,
    seed: int = 0,
    level: float = 0.95,
) -> RareRate | None:
    """The share of robots (normal errors) whose error exceeds 1 at one (pose, block) or
    more, by importance sampling of the union (module docstring); None for other errors, for
    rates that underflow, and where the direction draws would accept fewer than
    :data:`MIN_ACCEPTANCE` of their proposals (blocks of four rows or more: a plain Monte
    Carlo is then the faster estimate).

    Examples
    --------
    >>> import numpy as np
    >>> from mechtol import ToleranceProblem
    >>> from mechtol.tolerancing.statistical import ErrorDistribution
    >>> one = ToleranceProblem.of(np.array([[[1.0, 0.0]]]), 1.0)   # P(|z| > 4.5) = 6.8 ppm
    >>> r = rare_robot_rate(one, [2 / 3, 1.0], ErrorDistribution("normal"), samples=20_000)
    >>> bool(r.interval[0] <= 6.795e-6 <= r.interval[1]), round(r.estimate * 1e6, 2)
    (True, 6.8)
    """
    if distribution.kind != "normal":
        return None
    d = problem.check_tolerances(tolerances)
    events, var = _events(problem, d, distribution)
    M = problem.normalized
    if not events or _acceptance(M, events, var) < MIN_ACCEPTANCE:
        return None  # no rate to weigh, or directions too rare to draw: the plain sample
    gen = np.random.default_rng(seed)
    lo = np.array([e[2] for e in events])
    hi = np.array([e[3] for e in events])
    R = float(hi.sum())
    alpha = hi / R
    counts = gen.multinomial(samples, alpha)
    X = np.vstack([_conditional(M[k][rows], var, int(c), gen)
                   for (rows, k, _, _), c in zip(events, counts) if c])  # fmt: skip
    inside = _inside(X, M, events)
    # w = 1 / Σ_j α_j 1[δ ∈ E_j] / p_j; each drawn δ lies in its own event (a hair's rounding
    # aside: then it lies in none and weighs the most, R)
    low = 1.0 / np.maximum(inside @ (alpha / np.maximum(lo, 1e-300)), 1.0 / R)
    high = 1.0 / np.maximum(inside @ (alpha / hi), 1.0 / R)
    eps = R * np.sqrt(np.log(2.0 / (1.0 - level)) / (2.0 * len(X)))
    est = 0.5 * (float(low.mean()) + float(high.mean()))
    interval = (max(float(low.mean()) - eps, 0.0), min(float(high.mean()) + eps, 1.0))
    interval = (float(interval[0]), float(interval[1]))
    return RareRate(est, interval, len(X), R)
