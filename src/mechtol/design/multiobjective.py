"""Two-objective dimensioning by the ε-constraint method (Lin 1976; Brahmia et al. 2022, sec. 3).

One objective is optimised, the other becomes a constraint ``g(x) ≤ ε``; sweeping ε gives the
Pareto front.  The objectives met in mechanism design (a workspace area, a worst condition
number over the workspace) are computed on grids and so are only piecewise smooth: the search
evaluates a design grid once, takes the best feasible grid design for each ε and polishes it
with Nelder-Mead (infeasible designs act as walls).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TypedDict, Unpack

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize

from .._validation import positive_int
from ..errors import InputError, MechtolError
from .dimensioning import forked_map

__all__ = ["EpsilonDesign", "ParetoFront", "epsilon_constraint", "pareto_front"]

Criterion = Callable[[NDArray[np.float64]], float]


class GridKeywords(TypedDict, total=False):
    """The search of :func:`pareto_front` (see its parameters)."""

    grid: int
    polish: bool
    workers: int


@dataclass(frozen=True)
class EpsilonDesign:
    """The optimum of one ε-constraint problem.

    Attributes
    ----------
    names : tuple of str
        Design variables.
    x : ndarray
        The design.
    objective, constraint : float
        Their values at ``x``.
    epsilon : float
        The bound on the constraint.
    objective_name, constraint_name : str
        Names, for reports.
    at_bounds : tuple of str
        Design variables at a bound, within 1 % of their range (``"La = 0.6 (upper)"``):
        the optimum is decided there.
    binding : bool
        Whether the constraint is active (within 1 % of ε).
    """

    names: tuple[str, ...]
    x: NDArray[np.float64]
    objective: float
    constraint: float
    epsilon: float
    objective_name: str
    constraint_name: str
    at_bounds: tuple[str, ...]
    binding: bool

    def __repr__(self) -> str:
        xs = ", ".join(f"{n}={v:.4g}" for n, v in zip(self.names, self.x))
        return (
            f"EpsilonDesign({xs}; {self.objective_name}={self.objective:.6g}, "
            f"{self.constraint_name}={self.constraint:.4g} ≤ {self.epsilon:g})"
        )


@dataclass(frozen=True)
class ParetoFront:
    """Optima of the ε-constraint problem for a sweep of ε (NaN where none is feasible).

    ``smallest_constraint`` is the least constraint value met on the search grid.
    """

    names: tuple[str, ...]
    epsilons: NDArray[np.float64]
    objectives: NDArray[np.float64]
    constraints: NDArray[np.float64]
    designs: NDArray[np.float64]
    objective_name: str
    constraint_name: str
    smallest_constraint: float

    def __repr__(self) -> str:
        ok = np.isfinite(self.objectives)
        rng = (
            f"{np.nanmin(self.objectives):.4g} to {np.nanmax(self.objectives):.4g}"
            if ok.any()
            else "none feasible"
        )
        return (
            f"ParetoFront({self.objective_name} against {self.constraint_name} ≤ ε, "
            f"{len(self.epsilons)} values of ε; {rng})"
        )


def _evaluator(objective: Criterion, constraint: Criterion):
    cache: dict[tuple, tuple[float, float]] = {}

    def ev(x: NDArray) -> tuple[float, float]:
        key = tuple(np.round(x, 12))
        if key not in cache:
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    f, g = float(objective(x)), float(constraint(x))
            except MechtolError:
                f, g = np.nan, np.nan
            cache[key] = (f, g) if np.isfinite(f) and np.isfinite(g) else (np.nan, np.nan)
        return cache[key]

    return ev


def _polish(ev, x0: NDArray, b: NDArray, eps: float, sign: float, step: NDArray) -> NDArray:
    span = b[:, 1] - b[:, 0]

    def fun(u: NDArray) -> float:
        x = b[:, 0] + u * span
        if np.any(u < 0) or np.any(u > 1):
            return np.inf
        f, g = ev(x)
        return -sign * f if np.isfinite(f) and g <= eps else np.inf

    u0 = (x0 - b[:, 0]) / span
    simplex = np.vstack(
        [u0]
        + [u0 + np.eye(len(u0))[i] * step[i] * (1 if u0[i] < 0.5 else -1) for i in range(len(u0))]
    )
    res = minimize(
        fun,
        u0,
        method="Nelder-Mead",
        options={"initial_simplex": simplex, "xatol": 1e-4, "fatol": 1e-9, "maxfev": 300},
    )
    return b[:, 0] + np.clip(res.x, 0, 1) * span if np.isfinite(res.fun) else x0


def pareto_front(
    objective: Criterion,
    constraint: Criterion,
    bounds: Sequence[tuple[float, float]],
    epsilons: ArrayLike,
    *,
    names: Sequence[str] | None = None,
    maximize: bool = True,
    labels: tuple[str, str] = ("objective", "constraint"),
    **search: Unpack[GridKeywords],
) -> ParetoFront:
    """Optimise ``objective`` subject to ``constraint(x) ≤ ε`` for each ε.

    Parameters
    ----------
    objective, constraint : callable
        ``f(x) -> float``.  A design either cannot evaluate (MechtolError, NaN) is infeasible.
    bounds : sequence of (float, float)
        Finite bounds of each design variable.
    epsilons : array_like
        Values of ε.
    names : sequence of str, optional
        Names of the design variables.
    maximize : bool
        Maximise the objective (a workspace area) rather than minimise it.
    labels : (str, str)
        Names of the objective and of the constraint, for reports.
    **search
        The search (:class:`GridKeywords`):

        ``grid`` (int, default 5)
            Grid values per design variable for the global stage (``grid ** l``
            evaluations).
        ``polish`` (bool, default True)
            Refine each grid optimum with Nelder-Mead.
        ``workers`` (int, default 1)
            Processes for the polishes (one per ε, independent: the same front for any
            number).

    Returns
    -------
    ParetoFront
    """
    b = np.asarray(bounds, dtype=float)
    if b.ndim != 2 or b.shape[1] != 2 or not np.all(np.isfinite(b)) or np.any(b[:, 0] >= b[:, 1]):
        raise InputError(f"bounds must be finite (low, high) pairs with low < high, got {bounds!r}")
    eps = np.atleast_1d(np.asarray(epsilons, dtype=float))
    if eps.size == 0 or not np.all(np.isfinite(eps)):
        raise InputError(f"epsilons must be finite numbers, got {epsilons!r}")
    unknown = [k for k in search if k not in GridKeywords.__annotations__]
    if unknown:
        raise InputError(f"unknown search option {unknown[0]!r}; the options are grid, "
                         "polish, workers")  # fmt: skip
    grid, polish = search.get("grid", 5), search.get("polish", True)
    workers = search.get("workers", 1)
    objective_name, constraint_name = labels
    if isinstance(grid, bool) or int(grid) != grid or grid < 2:
        raise InputError(f"grid must be an integer ≥ 2, got {grid!r}")
    positive_int(workers, "workers")
    l = len(b)
    names = tuple(names) if names is not None else tuple(f"x{i + 1}" for i in range(l))
    if len(names) != l:
        raise InputError(f"{len(names)} names given for {l} design variables")
    ev = _evaluator(objective, constraint)
    axes = [np.linspace(lo, hi, int(grid)) for lo, hi in b]
    mesh = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, l)
    vals = np.array([ev(x) for x in mesh])
    sign = 1.0 if maximize else -1.0
    starts = {}  # the best grid design meeting each ε
    for n, e in enumerate(eps):
        ok = np.isfinite(vals[:, 0]) & (vals[:, 1] <= e)
        if ok.any():
            starts[n] = mesh[np.flatnonzero(ok)[np.argmax(sign * vals[ok, 0])]]
    if polish:  # independent searches, one per ε
        step = np.full(l, 1.0 / (grid - 1))
        done = forked_map(lambda t: _polish(ev, t[1], b, eps[t[0]], sign, step),
                          list(starts.items()), workers)  # fmt: skip
        starts = dict(zip(starts, done))
    out_x = np.array([starts.get(n, np.full(l, np.nan)) for n in range(len(eps))])
    fg = np.array([ev(starts[n]) if n in starts else (np.nan, np.nan) for n in range(len(eps))])
    return ParetoFront(
        names,
        eps,
        fg[:, 0],
        fg[:, 1],
        out_x,
        objective_name,
        constraint_name,
        float(np.nanmin(vals[:, 1], initial=np.inf)),
    )


def epsilon_constraint(
    objective: Criterion,
    constraint: Criterion,
    bounds: Sequence[tuple[float, float]],
    epsilon: float,
    **options,
) -> EpsilonDesign:
    """Optimise ``objective`` subject to ``constraint(x) ≤ epsilon`` (one point of the front).

    Takes the options of :func:`pareto_front`.

    Raises
    ------
    InputError
        When no design on the grid meets the constraint (the message gives the smallest
        constraint value found).
    """
    front = pareto_front(objective, constraint, bounds, [epsilon], **options)
    if not np.isfinite(front.objectives[0]):
        raise InputError(
            f"no design meets {front.constraint_name} ≤ {epsilon:g} on the search grid; "
            f"the smallest value found is {front.smallest_constraint:.4g}"
        )
    b = np.asarray(bounds, dtype=float)
    x = front.designs[0]
    # the polish can stop short of an active bound (PAR2: Lb = 0.449 for 0.45): within
    # 1 % of the range counts as at the bound
    tol = 1e-2 * (b[:, 1] - b[:, 0])
    at = tuple(
        f"{n} = {v:.4g} ({'lower' if abs(v - lo) <= t else 'upper'})"
        for n, v, (lo, hi), t in zip(front.names, x, b, tol)
        if abs(v - lo) <= t or abs(v - hi) <= t
    )
    g = float(front.constraints[0])
    return EpsilonDesign(
        front.names,
        x,
        float(front.objectives[0]),
        g,
        float(epsilon),
        front.objective_name,
        front.constraint_name,
        at,
        bool(g >= epsilon - 0.01 * abs(epsilon)),
    )
