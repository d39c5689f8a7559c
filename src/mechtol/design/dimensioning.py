"""Robust dimensioning: choose the design variables that minimise a robustness index.

Caro et al. (2005, secs 3 and 5) minimise RI2 (the largest singular value of the
sensitivity Jacobian) under feasibility constraints, then, when the minimum is
reached on a whole set of designs (the circle ``C_rob`` of the 2R arm, eq. 12),
choose within that set by a second criterion such as dexterity (eq. 13).

:func:`robust_dimensions` does both with a multi-start local optimiser
(SLSQP); :func:`evaluate_grid` evaluates an index on a grid, for plots and to
check the optimiser.
"""

from __future__ import annotations

import dataclasses
import multiprocessing as mp
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal, TypedDict, Unpack

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize

from .._blas import one_blas_thread
from .._validation import positive_int
from ..errors import InputError, MechtolError

__all__ = [
    "DesignGrid",
    "RobustDesign",
    "evaluate_grid",
    "robust_dimensions",
    "secondary_design",
]

Method = Literal["SLSQP", "Nelder-Mead"]
Index = Callable[[NDArray[np.float64]], float]
Constraint = Callable[[NDArray[np.float64]], ArrayLike]


class SearchKeywords(TypedDict, total=False):
    """The multi-start search of :func:`robust_dimensions` (see its parameters)."""

    starts: int
    rng: np.random.Generator | int | None
    set_rtol: float
    method: Method
    workers: int


@dataclass(frozen=True)
class _Search:
    """The search's settings, checked once."""

    starts: int = 16
    rng: np.random.Generator | int | None = None
    set_rtol: float = 1e-6
    method: Method = "SLSQP"
    workers: int = 1

    @classmethod
    def of(cls, given: SearchKeywords) -> _Search:
        unknown = [k for k in given if k not in SearchKeywords.__annotations__]
        if unknown:
            raise InputError(f"unknown search option {unknown[0]!r}; the options are "
                             f"{', '.join(SearchKeywords.__annotations__)}")  # fmt: skip
        return cls(**given)

    def __post_init__(self) -> None:
        if self.method not in ("SLSQP", "Nelder-Mead"):
            raise InputError(f"method={self.method!r}; use 'SLSQP' or 'Nelder-Mead'")
        for key in ("starts", "workers"):
            positive_int(getattr(self, key), key)
        if not np.isfinite(self.set_rtol) or self.set_rtol <= 0:
            raise InputError(f"set_rtol must be finite and > 0, got {self.set_rtol!r}")


@dataclass(frozen=True)
class RobustDesign:
    """Result of :func:`robust_dimensions`.

    Attributes
    ----------
    names : tuple of str
        Design variables.
    x : ndarray
        The chosen design (the secondary optimum when a secondary criterion is given).
    index : float
        Value of the robustness index at ``x``.
    minimum : float
        Smallest index value found over all starts.
    criterion : str
        Name of the index (``"RI2"``).
    unique : bool
        False when distinct designs reach the minimum (the optimum is a set).
    optimal_set : ndarray, shape (m, l)
        Distinct designs found at the minimum (within ``set_rtol``).
    secondary : float or None
        Value of the secondary criterion at ``x``.
    secondary_criterion : str or None
        Its name.
    starts, converged : int
        Number of starts and of starts that converged to a feasible point.
    status : str
        ``"optimal"``, or ``"optimal set"`` when the minimum is not unique.
    """

    names: tuple[str, ...]
    x: NDArray[np.float64]
    index: float
    minimum: float
    criterion: str
    unique: bool
    optimal_set: NDArray[np.float64]
    secondary: float | None
    secondary_criterion: str | None
    starts: int
    converged: int
    status: str

    def __repr__(self) -> str:
        xs = ", ".join(f"{n}={v:.6g}" for n, v in zip(self.names, self.x))
        extra = ""
        if self.secondary is not None:
            extra = f", {self.secondary_criterion}={self.secondary:.6g}"
        return (
            f"RobustDesign({self.status}: {xs}; {self.criterion}={self.index:.6g}{extra}; "
            f"{len(self.optimal_set)} distinct optima from {self.converged}/{self.starts} starts)"
        )

    def to_dict(self) -> dict[str, object]:
        """Plain-JSON form."""
        return {
            "names": list(self.names),
            "x": self.x.tolist(),
            "index": self.index,
            "minimum": self.minimum,
            "criterion": self.criterion,
            "unique": self.unique,
            "optimal_set": self.optimal_set.tolist(),
            "secondary": self.secondary,
            "secondary_criterion": self.secondary_criterion,
            "starts": self.starts,
            "converged": self.converged,
            "status": self.status,
        }


@dataclass(frozen=True)
class DesignGrid:
    """An index evaluated on a rectangular grid of designs (NaN where infeasible)."""

    names: tuple[str, ...]
    axes: tuple[NDArray[np.float64], ...]
    values: NDArray[np.float64]
    criterion: str

    @property
    def feasible(self) -> bool:
        """True when at least one design on the grid could be evaluated."""
        return bool(np.isfinite(self.values).any())

    @property
    def minimum(self) -> float:
        """Smallest finite value on the grid (NaN when no design is feasible)."""
        return float(np.nanmin(self.values)) if self.feasible else float("nan")

    def argmin(self) -> NDArray[np.float64]:
        """Design at the smallest value.

        Raises
        ------
        InputError
            When no design on the grid is feasible.
        """
        if not self.feasible:
            raise InputError(f"no feasible design on the {self.criterion} grid")
        idx = np.unravel_index(int(np.nanargmin(self.values)), self.values.shape)
        return np.array([ax[i] for ax, i in zip(self.axes, idx)])

    def __repr__(self) -> str:
        shape = "x".join(str(a.size) for a in self.axes)
        over = ", ".join(self.names)
        return f"DesignGrid({self.criterion} on {shape} grid over {over}; min {self.minimum:.6g})"


def _bounds(bounds: Sequence[tuple[float, float]]) -> NDArray:
    b = np.asarray(bounds, dtype=float)
    if b.ndim != 2 or b.shape[1] != 2:
        raise InputError(f"bounds must be a sequence of (low, high) pairs, got {bounds!r}")
    bad = np.flatnonzero(~(np.isfinite(b).all(axis=1) & (b[:, 0] < b[:, 1])))
    if bad.size:
        raise InputError(f"bounds[{bad[0]}] = {tuple(b[bad[0]])} must be finite with low < high")
    return b


def _safe(fun: Callable[[NDArray], ArrayLike]) -> Callable[[NDArray], NDArray]:
    """Evaluate ``fun``; a design it rejects (MechtolError, non-finite) gives NaN."""

    def wrapped(x: NDArray) -> NDArray:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                return np.atleast_1d(np.asarray(fun(x), dtype=float))
        except MechtolError:
            return np.array([np.nan])

    return wrapped


def _scalar(fun: Callable[[NDArray], ArrayLike], what: str) -> Callable[[NDArray], NDArray]:
    """Like :func:`_safe`, for a criterion that must return one number."""
    safe = _safe(fun)

    def wrapped(x: NDArray) -> NDArray:
        v = safe(x)
        if v.size != 1:
            raise InputError(f"the {what} must return one number, got {v.size} values")
        return v

    return wrapped


def _feasible(x: NDArray, constraints: Sequence[Constraint], index: Index, atol: float) -> bool:
    if not np.isfinite(_safe(index)(x)).all():
        return False
    return all(np.all(_safe(g)(x) >= -atol) for g in constraints)


def _starts(b: NDArray, n: int, rng: np.random.Generator, ok: Callable[[NDArray], bool]) -> list:
    """Uniform random feasible starting points (rejection sampling, bounded effort)."""
    out: list[NDArray] = []
    for _ in range(200 * n):
        x = b[:, 0] + rng.random(b.shape[0]) * (b[:, 1] - b[:, 0])
        if ok(x):
            out.append(x)
            if len(out) == n:
                break
    return out


def _local(
    objective: Callable[[NDArray], float],
    x0: NDArray,
    b: NDArray,
    cons: list[dict],
    method: Method = "SLSQP",
    maxiter: int = 500,
) -> tuple[NDArray, float, bool]:
    with warnings.catch_warnings(), one_blas_thread():
        warnings.simplefilter("ignore")
        if method == "SLSQP":
            res = minimize(
                objective,
                x0,
                method="SLSQP",
                bounds=b,
                constraints=cons,
                options={"maxiter": maxiter, "ftol": 1e-12},
            )
        else:
            # derivative-free: constraints and unevaluable designs become +inf
            def penalised(z: NDArray) -> float:
                if any(np.any(np.asarray(c["fun"](z)) < 0) for c in cons):
                    return np.inf
                v = objective(z)
                return v if np.isfinite(v) else np.inf

            res = minimize(
                penalised,
                x0,
                method="Nelder-Mead",
                bounds=b,
                options={"maxiter": 4000, "xatol": 1e-10, "fatol": 1e-13},
            )
    return res.x, float(res.fun), bool(res.success)


_JOB: Callable | None = None  # what forked workers run: inherited, never pickled


def forked_map(fn: Callable, items: Sequence, workers: int) -> list:
    """``[fn(x) for x in items]``, in order; with ``workers > 1`` in forked processes where
    the platform has fork (``fn`` may be a closure: a fork inherits it, only the items and
    the results are pickled).  For independent, deterministic calls: the same list."""
    global _JOB
    n = min(workers, len(items))
    if n < 2 or not fork_is_safe() or mp.current_process().daemon:
        return [fn(x) for x in items]
    _JOB = fn
    try:
        with mp.get_context("fork").Pool(n) as pool:
            return pool.map(_job, items, chunksize=1)
    finally:
        _JOB = None


def fork_is_safe() -> bool:
    """Fork exists here and this process runs one thread: a lock another thread holds at
    the fork stays held in the child forever (a test runner's IO thread left a figure
    process of ``reproduce`` waiting on one), so with other threads the work runs here."""
    import threading

    return "fork" in mp.get_all_start_methods() and threading.active_count() == 1


def _job(x: object) -> object:
    return _JOB(x)


def _distinct(points: list[NDArray], scale: NDArray, rtol: float) -> NDArray:
    out: list[NDArray] = []
    for p in points:
        if all(np.max(np.abs(p - q) / scale) > rtol for q in out):
            out.append(p)
    return np.array(out)


def robust_dimensions(
    index: Index,
    bounds: Sequence[tuple[float, float]],
    *,
    names: Sequence[str] | None = None,
    constraints: Sequence[Constraint] = (),
    criterion: str = "RI2",
    secondary: Index | None = None,
    secondary_criterion: str = "secondary criterion",
    **search: Unpack[SearchKeywords],
) -> RobustDesign:
    """Minimise a robustness index over the design variables (Caro 2005, sec. 3).

    Parameters
    ----------
    index : callable
        ``index(x) -> float`` to minimise (e.g. the global RI2 of the mechanism
        built at ``x``).  A design it cannot evaluate (raises a
        :class:`~mechtol.MechtolError`, returns NaN) counts as infeasible.
    bounds : sequence of (float, float)
        Finite lower and upper bound of each design variable.
    names : sequence of str, optional
        Names of the design variables.
    constraints : sequence of callable
        Each ``g(x)`` returns a value or vector that must be ``>= 0``
        (e.g. the reach margin of every target point).
    criterion : str
        Name of the index, for the result.
    secondary : callable, optional
        A second criterion minimised over the optimal set: ``min secondary(x)``
        subject to ``index(x) <= minimum * (1 + set_rtol)`` and the constraints.
    secondary_criterion : str
        Its name.
    **search
        The multi-start search (:class:`SearchKeywords`):

        ``starts`` (int, default 16)
            Number of feasible random starts.
        ``rng`` (numpy.random.Generator, int or None, default None)
            Seed or generator for the starting points.
        ``set_rtol`` (float, default 1e-6)
            Designs whose index is within ``set_rtol`` (relative) of the minimum are
            optimal; distinct ones (relative distance above ``sqrt(set_rtol)``
            of the bound range) make the optimum a set.
        ``method`` ({"SLSQP", "Nelder-Mead"}, default "SLSQP")
            Local optimiser: SLSQP (smooth index and constraints) or Nelder-Mead
            (non-smooth index; constraints and unevaluable designs act as walls).
        ``workers`` (int, default 1)
            Processes for the local searches of the starts (forked where the platform can;
            otherwise one): they are independent, so the result is the same for any number.

    Returns
    -------
    RobustDesign

    Raises
    ------
    InputError
        If no feasible starting point is found inside the bounds.
    """
    b = _bounds(bounds)
    l = b.shape[0]
    names = tuple(names) if names is not None else tuple(f"x{i + 1}" for i in range(l))
    if len(names) != l:
        raise InputError(f"{len(names)} names given for {l} design variables")
    s = _Search.of(search)
    method, set_rtol = s.method, s.set_rtol
    gen = np.random.default_rng(s.rng)
    f = _scalar(index, criterion)
    atol = 1e-9
    cons = [{"type": "ineq", "fun": _safe(g)} for g in constraints]
    x0s = _starts(b, s.starts, gen, lambda x: _feasible(x, constraints, index, atol))
    if not x0s:
        raise InputError("no feasible design found inside the bounds; check bounds and constraints")

    found: list[tuple[float, NDArray]] = []
    def local(x0: NDArray) -> tuple[NDArray, float, bool]:
        return _local(lambda z: float(f(z)[0]), x0, b, cons, method)

    for x, _, _ in forked_map(local, x0s, s.workers):
        if _feasible(x, constraints, index, 1e-7):
            found.append((float(f(x)[0]), x))
    if not found:
        raise InputError("the optimiser found no feasible design; check bounds and constraints")
    best = min(v for v, _ in found)
    band = best + set_rtol * max(abs(best), 1.0)
    optimal = [x for v, x in sorted(found, key=lambda t: t[0]) if v <= band]
    opt_set = _distinct(optimal, b[:, 1] - b[:, 0], np.sqrt(set_rtol))
    unique = len(opt_set) == 1
    design = RobustDesign(
        names=names,
        x=opt_set[0],
        index=best,
        minimum=best,
        criterion=criterion,
        unique=unique,
        optimal_set=opt_set,
        secondary=None,
        secondary_criterion=None,
        starts=len(x0s),
        converged=len(found),
        status="optimal" if unique else "optimal set",
    )
    if secondary is None:
        return design
    return secondary_design(
        design, index, secondary, b, constraints=constraints,
        secondary_criterion=secondary_criterion, set_rtol=set_rtol, method=method,
    )  # fmt: skip


def secondary_design(
    design: RobustDesign,
    index: Index,
    secondary: Index,
    bounds: Sequence[tuple[float, float]],
    *,
    constraints: Sequence[Constraint] = (),
    secondary_criterion: str = "secondary criterion",
    **search: Unpack[SearchKeywords],
) -> RobustDesign:
    """The second stage of :func:`robust_dimensions` on its result without one: the same
    design as ``robust_dimensions(..., secondary=secondary)`` with the same other
    arguments, without repeating the searches of the first stage (several secondary
    criteria on one optimal set).  Of the search, ``set_rtol`` and ``method`` apply."""
    s = _Search.of(search)
    set_rtol, method = s.set_rtol, s.method
    b = _bounds(bounds)
    cons = [{"type": "ineq", "fun": _safe(g)} for g in constraints]
    best = design.minimum
    band = best + set_rtol * max(abs(best), 1.0)
    x, sec = _secondary(secondary, index, band, design.optimal_set, b, cons, constraints, method)
    value = float(_scalar(index, design.criterion)(x)[0])
    return dataclasses.replace(
        design, x=x, index=value, secondary=sec, secondary_criterion=secondary_criterion
    )


def _secondary(
    secondary: Index,
    index: Index,
    band: float,
    opt_set: NDArray,
    b: NDArray,
    cons: list[dict],
    constraints: Sequence[Constraint],
    method: Method,
) -> tuple[NDArray, float]:
    f, g = _scalar(index, "index"), _scalar(secondary, "secondary criterion")
    all_cons = [*cons, {"type": "ineq", "fun": lambda z: band - f(z)}]
    best_x, best_v = opt_set[0], float(g(opt_set[0])[0])
    # a few optima spread over the set are enough starting points for the second stage
    picks = opt_set[np.unique(np.linspace(0, len(opt_set) - 1, min(len(opt_set), 6)).astype(int))]
    for x0 in picks:
        # the optimal set is a thin band around a kink of the index: SLSQP's progress
        # stalls there, so the second stage gets a shorter iteration budget
        x, _, _ = _local(lambda z: float(g(z)[0]), x0, b, all_cons, method, maxiter=60)
        v = float(g(x)[0])
        if (
            float(f(x)[0]) <= band * (1 + 1e-9)
            and _feasible(x, constraints, index, 1e-7)
            and v < best_v
        ):
            best_x, best_v = x, v
    return best_x, best_v


def evaluate_grid(
    index: Callable[[NDArray[np.float64]], ArrayLike],
    axes: Sequence[ArrayLike],
    *,
    names: Sequence[str] | None = None,
    criterion: str = "RI2",
    vectorized: bool = False,
) -> DesignGrid:
    """Evaluate an index on the grid spanned by ``axes``.

    Parameters
    ----------
    index : callable
        ``index(x) -> float``; with ``vectorized=True``, ``index(X)`` takes an
        ``(m, l)`` array of designs and returns ``m`` values (one batched call).
    axes : sequence of array_like
        Grid values of each design variable.
    names : sequence of str, optional
        Names of the design variables.
    criterion : str
        Name of the index.
    vectorized : bool
        Whether ``index`` accepts a batch of designs.
    """
    ax = tuple(np.asarray(a, dtype=float).ravel() for a in axes)
    if not ax or any(a.size == 0 for a in ax):
        raise InputError("every grid axis needs at least one value")
    names = tuple(names) if names is not None else tuple(f"x{i + 1}" for i in range(len(ax)))
    if len(names) != len(ax):
        raise InputError(f"{len(names)} names given for {len(ax)} grid axes")
    mesh = np.stack(np.meshgrid(*ax, indexing="ij"), axis=-1).reshape(-1, len(ax))
    if vectorized:
        with np.errstate(invalid="ignore", divide="ignore"):
            vals = np.asarray(index(mesh), dtype=float).ravel()
        if vals.size != len(mesh):
            raise InputError(
                f"the vectorised index returned {vals.size} values for {len(mesh)} designs"
            )
    else:
        safe = _safe(index)
        vals = np.array([safe(x)[0] for x in mesh])
    vals = np.where(np.isfinite(vals), vals, np.nan).reshape(tuple(a.size for a in ax))
    return DesignGrid(names, ax, vals, criterion)
