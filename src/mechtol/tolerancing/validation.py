"""Validation of a tolerance box, independent of how it was synthesised.

* :func:`worst_case` — the exact linearised worst-case error at every pose (the
  corner oracle of :mod:`mechtol.tolerancing.corners`, or brute force over all ``2^l`` corners).
* :func:`validate_box` — the same plus the full non-linear model evaluated at the
  worst corners (all corners for small ``l``; a local corner search on top for
  large ``l``), with the excess over ``C`` reported honestly.
* :func:`monte_carlo` — seeded uniform or normal deviations, vectorised over
  samples × poses, with the reject rate, its 95 % Wilson interval and the yield.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._progress import report
from .._validation import frozen
from ..errors import InputError
from .accuracy import Accuracy
from .corners import all_corners
from .problem import ToleranceProblem
from .statistical.distributions import ErrorDistribution

__all__ = ["BoxValidation", "MonteCarlo", "WorstCase", "monte_carlo", "validate_box", "worst_case"]

_ALL_CORNERS_UP_TO = 12  # non-linear check visits all 2^l corners up to this many variables


@dataclass(frozen=True)
class WorstCase:
    """Exact linearised worst case of a box at every pose.

    Attributes
    ----------
    errors : ndarray, shape (k,)
        Worst error at each pose, divided by C.
    corners : ndarray of int8, shape (k, l)
        The worst corner at each pose.
    poses : tuple of str
        Pose labels.
    block_errors : ndarray, shape (k, blocks), optional
        With separately bounded blocks (position and orientation): each block's worst error
        / its own bound at each pose (``errors`` is their maximum).
    block_labels : tuple of str
        The blocks' names (``position``, ``orientation``); empty without blocks.
    """

    errors: NDArray[np.float64]
    corners: NDArray[np.int8]
    poses: tuple[str, ...]
    block_errors: NDArray[np.float64] | None = None
    block_labels: tuple[str, ...] = ()

    @property
    def worst(self) -> float:
        """Largest error / C over the poses."""
        return float(self.errors.max())

    @property
    def worst_pose(self) -> str:
        """Pose of the largest error."""
        return self.poses[int(np.argmax(self.errors))]

    @property
    def passed(self) -> bool:
        """No reject: the worst error is within the bound (1e-9 relative slack)."""
        return self.worst <= 1.0 + 1e-9

    def __repr__(self) -> str:
        k = int(np.argmax(self.errors))
        verdict = "no reject" if self.passed else "REJECTS"
        return (
            f"WorstCase({verdict}: error/C = {self.errors[k]:.6f} at {self.poses[k]}, "
            f"corner {self.corners[k].tolist()})"
        )


def worst_case(
    source, tolerances: ArrayLike, bound: float | Accuracy | None = None, *,
    brute_force: bool = False,
) -> WorstCase:  # fmt: skip
    """Exact linearised worst case of the box ``|δx| ≤ tolerances`` at every pose.

    Parameters
    ----------
    source : ToleranceProblem, Mechanism, Sensitivity or array_like
        The problem (its corners are reused), or what to build it from.
    tolerances : array_like or ToleranceBox
        Half-widths Δ (SI).
    bound : float or Accuracy, optional
        The requirement C (optional for a problem, which carries it).
    brute_force : bool
        Visit all ``2^l`` corners instead of the candidate corners (``l ≤ 20``): an
        independent check of the oracle.

    Examples
    --------
    >>> from mechtol.models import planar_2r
    >>> arm = planar_2r(5.61, 3.97, [(1, 5), (2, 7), (3, 7), (4, 6)])  # Caro 2005, sec. 5.1
    >>> wc = worst_case(arm, [5e-6, 5e-6], 10e-6)
    >>> wc.worst_pose, round(wc.worst, 4), wc.passed
    ('P1', 0.8593, True)
    """
    problem = ToleranceProblem.of(source, bound)
    d = problem.check_tolerances(tolerances)
    if not brute_force:
        errs, cs = problem.worst_corners(d)
        return WorstCase(frozen(errs), cs, problem.poses.labels, *_blocks_of(problem, d))
    J = problem.jacobians
    if J.shape[2] > 20:
        raise InputError(f"brute force over 2^{J.shape[2]} corners is too many; use the oracle")
    S = all_corners(J.shape[2])
    errs, cs = np.empty(len(J)), np.empty((len(J), J.shape[2]), np.int8)
    acc = problem.accuracy
    blocks = np.empty((len(J), acc.block_count))
    for k, Jk in enumerate(J):
        e = acc.block_norms((S * d) @ Jk.T)  # (2^l, blocks)
        i = int(np.argmax(e.max(axis=1)))
        errs[k], cs[k], blocks[k] = e[i].max(), S[i], e.max(axis=0)
    extra = (frozen(blocks), acc.labels) if acc.blocks is not None else (None, ())
    return WorstCase(frozen(errs), cs, problem.poses.labels, *extra)


def _blocks_of(problem: ToleranceProblem, d: NDArray) -> tuple:
    """``block_errors`` and ``block_labels`` of a WorstCase (none without blocks)."""
    if problem.accuracy.blocks is None:
        return None, ()
    return frozen(problem.worst_blocks(d)[0]), problem.accuracy.labels



@dataclass(frozen=True)
class BoxValidation:
    """Linear and non-linear validation of a box at every pose.

    Attributes
    ----------
    linear : WorstCase
        Exact linearised worst case.
    nonlinear_errors : ndarray, shape (k,)
        Worst error / C of the full model over the corners visited, per pose.
    nonlinear_corners : ndarray of int8, shape (k, l)
        Where it occurs.
    margin : float
        The relative margin asked for (the box passes if errors ≤ 1 - margin).
    corners_visited : int
        Corners evaluated per pose with the full model.
    nonlinear_blocks : ndarray, shape (k, blocks), optional
        With separately bounded blocks: each block's worst full-model error / its bound
        (each block searched from its own linear worst corner).
    """

    linear: WorstCase
    nonlinear_errors: NDArray[np.float64]
    nonlinear_corners: NDArray[np.int8]
    margin: float
    corners_visited: int
    nonlinear_blocks: NDArray[np.float64] | None = None

    @property
    def worst_nonlinear(self) -> float:
        """Largest non-linear error / C."""
        return float(self.nonlinear_errors.max())

    @property
    def worst_nonlinear_pose(self) -> str:
        """Pose of the largest non-linear error."""
        return self.linear.poses[int(np.argmax(self.nonlinear_errors))]

    @property
    def excess(self) -> float:
        """How far the non-linear error goes above C, relative (0 when within)."""
        return max(self.worst_nonlinear - 1.0, 0.0)

    @property
    def passed(self) -> bool:
        """Both checks within ``1 - margin``."""
        lim = 1.0 - self.margin + 1e-9
        return self.linear.worst <= lim and self.worst_nonlinear <= lim

    def __repr__(self) -> str:
        return (
            f"BoxValidation({'passed' if self.passed else 'FAILED'}: linear {self.linear.worst:.6f}"
            f" at {self.linear.worst_pose}, non-linear {self.worst_nonlinear:.6f} at "
            f"{self.worst_nonlinear_pose} (×C))"
        )

    def _repr_html_(self) -> str:
        from .._html import html_table

        return html_table(f"box validation: {'passed' if self.passed else 'FAILED'}",
                          ("check", "worst error / C", "at pose"),
                          [("exact worst case, linear", f"{self.linear.worst:.6f}",
                            self.linear.worst_pose),
                           ("full model at the corners", f"{self.worst_nonlinear:.6f}",
                            self.worst_nonlinear_pose)])  # fmt: skip


def _nonlinear_errors(problem: ToleranceProblem, S: NDArray, d: NDArray) -> NDArray:
    """Full-model error / C of each block at corners ``S`` (m, l), per pose: (m, k, blocks)."""
    return _nonlinear_batch(problem, S * d, blocks=True)


def validate_box(
    source,
    tolerances: ArrayLike,
    bound: float | Accuracy | None = None,
    *,
    margin: float = 0.0,
    search: bool = True,
) -> BoxValidation:
    """Validate a box with the linearised model and with the full non-linear model.

    Parameters
    ----------
    source : ToleranceProblem or Mechanism
        The problem built from a mechanism (its corners are reused), or the mechanism.
    tolerances : array_like or ToleranceBox
        Half-widths Δ (SI).
    bound : float or Accuracy, optional
        The requirement C (optional for a problem, which carries it).
    margin : float
        Required relative margin below C (e.g. 0.01 asks for errors ≤ 0.99 C), to
        absorb second-order effects.
    search : bool
        For more than 12 variables the full model is checked at each pose's exact linear
        worst corner (both signs); ``search`` then flips one sign at a time while the
        full-model error grows.  At most 12 variables: every corner.

    Examples
    --------
    >>> from mechtol.models import planar_2r
    >>> arm = planar_2r(5.61, 3.97, [(1, 5), (2, 7), (3, 7), (4, 6)])  # Caro 2005, sec. 5.1
    >>> v = validate_box(arm, [5e-6, 5e-6], 10e-6)
    >>> v.passed, v.corners_visited, round(v.worst_nonlinear, 4)
    (True, 4, 0.8593)
    """
    if not 0 <= margin < 1:
        raise InputError(f"margin must be in [0, 1), got {margin!r}")
    problem = ToleranceProblem.of(source, bound)
    problem.require_mechanism("validate_box")
    lin = worst_case(problem, tolerances)
    d = problem.check_tolerances(tolerances)
    B = problem.accuracy.block_count
    if d.size <= _ALL_CORNERS_UP_TO:
        S = all_corners(d.size)
        E = _nonlinear_errors(problem, S, d)  # (2^l, k, blocks)
        idx = np.argmax(E, axis=0)  # (k, blocks)
        blocks, cs = np.take_along_axis(E, idx[None], 0)[0], S[idx]
        visited = len(S)
    else:
        start = problem.worst_blocks(d)[1] if B > 1 else np.asarray(lin.corners)[:, None]
        found = [_corner_search(problem, d, start[:, b], b, search) for b in range(B)]
        blocks = np.stack([f[0] for f in found], axis=1)
        cs = np.stack([f[1] for f in found], axis=1)
        visited = sum(f[2] for f in found)
    b = np.argmax(blocks, axis=1)
    rows = np.arange(len(blocks))
    return BoxValidation(
        lin, frozen(blocks[rows, b]), np.asarray(cs[rows, b], np.int8), float(margin), visited,
        frozen(blocks) if B > 1 else None,
    )  # fmt: skip


def _corner_search(problem: ToleranceProblem, d, cs, block: int, search: bool):
    """Block ``block``'s full-model worst at each pose from its linear worst corner ``cs``
    (both signs), then one-sign flips while the error grows: errors, corners, visits."""
    cs = np.asarray(cs, dtype=np.int8).copy()
    e_plus = _paired_errors(problem, cs, d, block)
    e_minus = _paired_errors(problem, -cs, d, block)
    errs = np.maximum(e_plus, e_minus)
    cs = np.where((e_minus > e_plus)[:, None], -cs, cs)
    visited = 2 * len(cs)
    if search:
        errs, cs, extra = _flip_search(problem, d, errs, cs, block)
        visited += extra
    return errs, cs, visited


def _paired_errors(problem: ToleranceProblem, S: NDArray, d: NDArray, block: int = 0) -> NDArray:
    """Full-model error / C of block ``block`` at corner ``S[k]`` at pose ``k`` only: (k,).

    One call when the mechanism evaluates one design per pose (``performance_paired``);
    otherwise the distinct corners are evaluated at every pose and the pairs picked out.
    """
    paired = getattr(problem.mechanism, "performance_paired", None)
    if paired is None:
        uniq, inv = np.unique(S, axis=0, return_inverse=True)
        E = _nonlinear_errors(problem, uniq, d)[..., block]
        return E[inv.ravel(), np.arange(len(S))]
    x0, p0, q, rel_x, rel_f, f0 = _nominal(problem)
    dx = S * d
    F = np.asarray(paired(np.where(rel_x, x0 * (1 + dx), x0 + dx), p0, q), dtype=float)
    return problem.accuracy.block_norms(_deviation(F, f0, rel_f))[..., block]


def _nominal(problem: ToleranceProblem) -> tuple:
    """Nominal variables and parameters, poses, relative-variation masks, nominal performance
    of the problem's mechanism (computed once per problem)."""

    def make() -> tuple:
        mech = problem.require_mechanism("the full model")
        variables = tuple(mech.variables)
        x0 = np.array([v.nominal for v in variables])
        p0 = np.array([v.nominal for v in mech.parameters])
        q = mech.poses.values
        rel_x = np.array([v.variation == "relative" for v in variables])
        rel_f = np.array([o.variation == "relative" for o in mech.outputs])
        f0 = np.asarray(mech.performance(x0, p0, q), dtype=float)
        return x0, p0, q, rel_x, rel_f, f0

    return problem.memo("nominal_state", make)


def _deviation(F: NDArray, f0: NDArray, rel_f: NDArray) -> NDArray:
    """Performance change from nominal (relative for relative outputs)."""
    df = F - f0
    return np.where(rel_f, df / np.where(rel_f, f0, 1.0), df)


def _flip_search(problem: ToleranceProblem, d, errs, cs, block: int = 0, rounds: int = 3):
    """Adversarial local search: one-sign flips of each pose's worst corner."""
    l = d.size
    visited = 0
    for _ in range(rounds):
        improved = False
        for j in range(l):
            trial = cs.copy()
            trial[:, j] *= -1
            e = _paired_errors(problem, trial, d, block)  # pose k's flipped corner at pose k
            visited += len(trial)
            better = e > errs * (1 + 1e-12)
            if better.any():
                errs = np.where(better, e, errs)
                cs = np.where(better[:, None], trial, cs)
                improved = True
        if not improved:
            break
    return errs, cs, visited


@dataclass(frozen=True)
class MonteCarlo:
    """Monte Carlo validation of a box.

    Attributes
    ----------
    sample_errors : ndarray, shape (samples,)
        Worst error / C over the poses, per sampled mechanism.
    pose_max : ndarray, shape (k,)
        Largest error / C seen at each pose.
    reject_rate : float
        Fraction of sampled mechanisms with an error above C at some pose.
    reject_interval : tuple of float
        95 % Wilson confidence interval of the reject rate.
    model : str
        ``linear`` or ``nonlinear``.
    distribution : str
        ``uniform`` over the box, ``normal`` with Δ = k σ, or ``truncnormal`` (that normal
        truncated at ±Δ).
    pose_errors : ndarray, shape (keep, k)
        Error / C at every pose for the first ``keep`` samples (for plots like Caro fig. 16).
    undefined : int
        Sampled mechanisms whose performance is undefined (NaN: past a domain edge of the
        full model) at some pose; they count as rejects.
    total : int
        Number of sampled mechanisms (``sample_errors`` holds the first
        :data:`KEEP_SAMPLES` of them when there are more: memory stays bounded).
    max_error : float
        Largest error / C over every sample (NaN if a sample was undefined).
    pose_rejects : ndarray of int, shape (k,), optional
        Sampled mechanisms above C (or undefined) at each pose: each pose's own rate.
    """

    sample_errors: NDArray[np.float32] = field(repr=False)
    pose_max: NDArray[np.float64] = field(repr=False)
    pose_errors: NDArray[np.float32] = field(repr=False)
    reject_rate: float
    reject_interval: tuple[float, float]
    model: str
    distribution: str
    undefined: int = 0
    total: int = 0
    max_error: float = float("nan")
    pose_rejects: NDArray[np.int64] | None = field(default=None, repr=False)

    @property
    def yield_(self) -> float:
        """Fraction of good mechanisms, ``1 - reject_rate``."""
        return 1.0 - self.reject_rate

    @property
    def samples(self) -> int:
        """Number of sampled mechanisms."""
        return int(self.total or self.sample_errors.size)

    def __repr__(self) -> str:
        lo, hi = self.reject_interval
        return (
            f"MonteCarlo({self.samples} samples, {self.model}, {self.distribution}: reject rate "
            f"{self.reject_rate:.4%} [{lo:.4%}, {hi:.4%}], max error/C "
            f"{self.max_error:.4f}"
            + (f"; {self.undefined} undefined, counted as rejects)" if self.undefined else ")")
        )

    def _repr_html_(self) -> str:
        from .._html import html_table

        lo, hi = self.reject_interval
        return html_table(f"Monte Carlo, {self.model} model, {self.distribution}",
                          ("samples", "reject rate", "95 % interval", "yield", "max error / C"),
                          [(self.samples, f"{self.reject_rate:.4%}", f"[{lo:.4%}, {hi:.4%}]",
                            f"{self.yield_:.4%}", f"{self.max_error:.4f}")])  # fmt: skip


def _wilson(rejects: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    p = rejects / n
    den = 1 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    # no reject (or no pass) bounds the interval exactly, not to rounding (1e-19)
    lo = 0.0 if rejects == 0 else float(max(0.0, mid - half))
    hi = 1.0 if rejects == n else float(min(1.0, mid + half))
    return lo, hi


KEEP_SAMPLES = 1_000_000  # per-sample errors kept (for the histogram); every sample is counted
CHUNK = 20_000  # samples drawn and evaluated at once


def monte_carlo(
    source,
    tolerances: ArrayLike,
    bound: float | Accuracy | None = None,
    *,
    samples: int = 100_000,
    distribution: Literal["uniform", "normal", "truncnormal"] | ErrorDistribution = "uniform",
    model: Literal["linear", "nonlinear"] = "linear",
    rng: np.random.Generator | int | None = None,
    keep: int = 0,
) -> MonteCarlo:
    """Sample manufactured mechanisms in the box and count the rejects.

    Parameters
    ----------
    source : ToleranceProblem, Mechanism, Sensitivity or array_like
        The problem, or what to build it from (the full model needs a mechanism).
    tolerances : array_like or ToleranceBox
        Half-widths Δ (SI).
    bound : float or Accuracy, optional
        The requirement C (optional for a problem, which carries it).
    samples : int
        Number of sampled mechanisms.
    distribution : {"uniform", "normal", "truncnormal"} or ErrorDistribution
        Uniform in the box, normal with ``σ = Δ / k`` (not truncated), or that normal
        truncated at ±Δ; ``k = 3`` for a name, an
        :class:`~mechtol.tolerancing.statistical.ErrorDistribution` gives its own ``k``
        (one, or one per variable).
    model : {"linear", "nonlinear"}
        Linearised Jacobians or the full performance function.
    rng : numpy.random.Generator, int or None
        Seed or generator.
    keep : int
        Keep the per-pose errors of the first ``keep`` samples.

    The samples are drawn in chunks of :data:`CHUNK`: memory stays bounded by
    ``CHUNK × poses × outputs``.  Inside :func:`mechtol.reporting`, each chunk reports
    ``(done, samples)``.

    A sample whose performance is undefined (NaN) at some pose is a reject: a part that
    cannot be assembled or measured does not pass.

    Examples
    --------
    >>> from mechtol.models import planar_2r
    >>> arm = planar_2r(5.61, 3.97, [(1, 5), (2, 7), (3, 7), (4, 6)])  # Caro 2005, sec. 5.1
    >>> mc = monte_carlo(arm, [6e-6, 6e-6], 10e-6, samples=20_000, rng=1)
    >>> 0 < mc.reject_rate < 0.05, mc.reject_interval[0] <= mc.reject_rate
    (True, True)
    """
    if isinstance(samples, bool) or int(samples) != samples or samples < 1:
        raise InputError(f"samples must be a positive integer, got {samples!r}")
    samples = int(samples)
    dist = _distribution(distribution)
    if model not in ("linear", "nonlinear"):
        raise InputError(f"model {model!r}; use 'linear' or 'nonlinear'")
    problem = ToleranceProblem.of(source, bound)
    if model == "nonlinear":
        problem.require_mechanism("the non-linear model")
    gen = np.random.default_rng(rng)
    d = problem.check_tolerances(tolerances)
    k = dist.k_values(list(problem.names)) if dist.kind != "uniform" else None
    out = np.empty(min(samples, KEEP_SAMPLES), dtype=np.float32)
    pose_max = None
    kept: list[NDArray] = []
    rejects = undefined = 0
    top = -np.inf

    def draws():
        for start in range(0, samples, CHUNK):
            yield start, _draw(gen, dist.kind, min(CHUNK, samples - start), d, k)

    if model == "linear":  # the maxima come from the kernel's cache-resident slices
        results = _pipelined(problem, draws(), keep)
    else:
        results = ((start, *_nonlinear_worst(problem, dx, max(0, keep - start)))
                   for start, dx in draws())  # fmt: skip
    pose_rejects = None
    for start, worst, pm, E, counts in results:
        pose_rejects = counts if pose_rejects is None else pose_rejects + counts
        m = len(worst)
        rejects += int(np.sum(~(worst <= 1.0)))  # in float64, before the float32 store
        undefined += int(np.isnan(worst).sum())
        defined = worst[~np.isnan(worst)]
        if defined.size:
            top = max(top, float(defined.max()))
        if start < out.size:
            out[start : start + m] = worst[: out.size - start]
        if start < keep:
            kept.append(E[: keep - start].astype(np.float32))
        pose_max = pm if pose_max is None else np.maximum(pose_max, pm)
        report(start + m, samples)

    pose_errors = np.concatenate(kept) if kept else np.zeros((0, len(pose_max)), np.float32)
    return MonteCarlo(
        out,
        frozen(pose_max),
        pose_errors,
        rejects / samples,
        _wilson(rejects, samples),
        model,
        dist.kind,
        undefined,
        samples,
        float("nan") if undefined else top,
        pose_rejects,
    )


def _distribution(value) -> ErrorDistribution:
    if isinstance(value, ErrorDistribution):
        return value
    if not isinstance(value, str) or value not in ("uniform", "normal", "truncnormal"):
        raise InputError(f"distribution {value!r}; use 'uniform', 'normal' or 'truncnormal', "
                         "or an ErrorDistribution")  # fmt: skip
    return ErrorDistribution(value)


def _draw(gen, distribution: str, m: int, d: NDArray, k: NDArray | None) -> NDArray:
    """``m`` deviations ``(m, l)`` of half-widths ``d`` from ``distribution`` (``Δ = k σ``
    per variable for the normal kinds)."""
    # the products in place: the same values, and no second (m, l) array per chunk,
    # whose fresh pages (allocated and freed every chunk) cost more than the sampling
    if distribution == "uniform":  # uniform(-1, 1) is -1 + 2 u: the same values, faster
        dx = gen.random((m, d.size))
        dx *= 2.0
        dx -= 1.0
        dx *= d
    elif distribution == "truncnormal":  # inverse CDF on (Φ(-k), Φ(k))
        from scipy.special import ndtr, ndtri

        p = ndtr(k)
        dx = gen.uniform(1.0 - p, p, size=(m, d.size))
        ndtri(dx, out=dx)
        dx *= d / k
    else:
        dx = gen.standard_normal((m, d.size))
        dx *= d / k
    return dx


def _nonlinear_worst(problem: ToleranceProblem, dx: NDArray, keep: int):
    """The full model's ``(worst, pose_max, E, rejects)`` of :func:`_linear_errors` (NaN
    where undefined at some pose)."""
    E = _nonlinear_batch(problem, dx, fast=True)
    return E.max(axis=1), E.max(axis=0), E[:keep], np.count_nonzero(~(E <= 1.0), axis=0)


def _pipelined(problem: ToleranceProblem, draws, keep: int):
    """``(start, worst, pose_max, E)`` of each ``(start, dx)`` of ``draws``, in order: the
    linear kernel runs on two threads, each on half of a chunk, while the main thread draws
    the next (numpy releases the GIL in the products and the elementwise steps; the draws
    stay in the main thread, in order, so the samples are those of a serial run)."""
    _rows_t(problem)  # built once, before the threads

    def submit(start, dx):
        h, want = (len(dx) + 1) // 2, max(0, min(len(dx), keep - start))
        parts = [(dx[:h], min(h, want)), (dx[h:], max(0, want - h))]
        return start, [_Job(_linear_errors, problem, x, n) for x, n in parts if len(x)]

    def merged(start, jobs):
        out = [j.result() for j in jobs]
        worst = np.concatenate([o[0] for o in out])
        pm = np.max([o[1] for o in out], axis=0)
        counts = np.sum([o[3] for o in out], axis=0)
        return start, worst, pm, np.concatenate([o[2] for o in out]), counts

    prev = None
    for start, dx in draws:
        cur = submit(start, dx)
        if prev is not None:
            yield merged(*prev)
        prev = cur
    if prev is not None:
        yield merged(*prev)


class _Job(threading.Thread):
    """``fn(*args)`` on its own thread; :meth:`result` joins it.  A plain thread, not an
    executor: a Ctrl-C while waiting on a future's lock can leave the lock held (a CPython
    race) and hang the executor's exit; joining a thread shares no lock with it, and a
    daemon thread cannot hold the exit either."""

    def __init__(self, fn, *args) -> None:
        super().__init__(daemon=True)
        self.fn, self.args, self.out, self.err = fn, args, None, None
        self.start()

    def run(self) -> None:
        try:
            self.out = self.fn(*self.args)
        except BaseException as exc:  # raised again in the caller's thread
            self.err = exc

    def result(self):
        self.join()
        if self.err is not None:
            raise self.err
        return self.out


_SLICE = 1 << 16  # values of one slice's products (512 kB): they stay in cache
_SERIAL_GEMM = 1 << 19  # m·k·n of one product: OpenBLAS runs it on one thread


def _linear_errors(problem: ToleranceProblem, dx: NDArray, keep: int | None = None):
    """Linearised error / C of deviations ``dx`` (m, l) at every pose: (m, k); with ``keep``
    (the Monte Carlo) ``(worst, pose_max, E)``: the worst over the poses of each sample
    (m,), the worst over the samples at each pose (k,) and the errors of the first ``keep``
    samples (keep, k).

    What ``accuracy.norms`` of ``J δ`` gives, at matrix-product speed: the normalised
    Jacobians make the requirement a plain norm ≤ 1 per pose and block (``|·|`` ≤ 1 per row
    for per-axis bounds, one block per row); one product per output component and block
    fills a contiguous ``(s, k)`` array, the squares of the components add in place and the
    blocks meet in an elementwise maximum.  The samples go in slices that stay in cache
    while both maxima are taken from them (the pose maxima as a running elementwise maximum,
    reduced once at the end), and the products stay small enough (``m·k·n`` ≤ 2^19) that
    OpenBLAS keeps them on one thread: its threads made these tall, thin products many
    times slower, most of all on a busy machine.  The maxima are taken over the squared
    norms and only they (and the kept rows) are square-rooted: the square root is monotone
    and correctly rounded, so they are the very float64 values of the norms taken one by
    one."""
    squared = not problem.accuracy.per_axis
    Jc = _rows_t(problem)  # (r, blocks, l, k)
    r, b, l, k = Jc.shape
    m = len(dx)
    full = keep is None
    keep = m if full else keep
    step = max(1, min(m, max(8, min(_SLICE // (r * b * k), _SERIAL_GEMM // max(l * k, 1)))))
    F = np.empty((r, b, step, k))
    top = np.full((step, k), -np.inf)  # the running maximum over the slices
    worst = np.empty(m)
    kept = np.empty((keep, k))
    rejects = np.zeros(k, np.int64)  # samples above C at each pose (squared or not: > 1)
    for i in range(0, m, step):
        s = min(step, m - i)
        P = F[:, :, :s]
        for c in range(r):
            for j in range(b):
                np.matmul(dx[i : i + s], Jc[c, j], out=P[c, j])
        if squared:
            np.square(P, out=P)
        else:  # per axis: one block per row, one component (r = 1)
            np.abs(P, out=P)
        for c in range(1, r):
            np.add(P[0], P[c], out=P[0])
        E = P[0, 0]
        for j in range(1, b):  # the worst block of each pose
            np.maximum(E, P[0, j], out=E)
        np.max(E, axis=1, out=worst[i : i + s])
        np.maximum(top[:s], E, out=top[:s])
        if not full:
            rejects += np.count_nonzero(~(E <= 1.0), axis=0)
        if i < keep:
            kept[i : i + s] = E[: keep - i]
    pose_max = top.max(axis=0)
    if squared:
        for a in (worst, pose_max, kept):
            np.sqrt(a, out=a)
    return kept if full else (worst, pose_max, kept, rejects)


def _rows_t(problem: ToleranceProblem) -> NDArray:
    """The normalised Jacobians as ``(r, blocks, l, k)``, each ``(l, k)`` contiguous: output
    component ``c`` of block ``j`` at every pose, transposed (per-axis bounds: one block per
    output row, one component)."""

    def make() -> NDArray:
        if problem.accuracy.per_axis:  # each output row is its own requirement |·| ≤ 1
            V = problem.normalized[:, :, None, :]  # (k, n, 1, l)
        else:  # (k · blocks, r, l), pose-major
            V = problem.virtual
            V = V.reshape(len(problem.jacobians), -1, *V.shape[1:])
        return np.ascontiguousarray(V.transpose(2, 1, 3, 0))

    return problem.memo("rows_t", make)


def _nonlinear_batch(
    problem: ToleranceProblem, dx: NDArray, blocks: bool = False, fast: bool = False
) -> NDArray:
    """Full-model error / C for deviations ``dx`` (m, l) of the variables, per pose: (m, k),
    or per block with ``blocks``: (m, k, blocks).

    ``fast`` (the Monte Carlo): a chain's tool position by the tip-to-base pass of
    :func:`~mechtol.kinematics.grid.position_blocks`, the same to float64 rounding; without
    it, the mechanism's own batch (for a chain, ``Chain.forward``'s order of operations: the
    corner checks then agree with it to the last bit where it matters, as at a certificate's
    counterexample)."""
    mech, acc = problem.mechanism, problem.accuracy
    x0, p0, q, rel_x, rel_f, f0 = _nominal(problem)
    norm = acc.block_norms if blocks else acc.norms
    E = np.empty((len(dx), len(q)) + ((acc.block_count,) if blocks else ()))
    X = np.where(rel_x, x0 * (1 + dx), x0 + dx)
    if fast and _chain_errors(mech, X, q, f0, rel_f, acc, norm, E):
        return E
    batch = getattr(mech, "performance_batch", None)
    step = max(1, 200_000 // max(len(q), 1)) if batch else 1  # rows per call stay bounded
    for i in range(0, len(X), step):
        if batch:
            F = np.asarray(batch(X[i : i + step], p0, q), dtype=float)  # (m, k, n)
        else:  # the performance function is vectorised over poses only
            F = np.asarray(mech.performance(X[i], p0, q), dtype=float)[None]
        E[i : i + step] = norm(_deviation(F, f0, rel_f))
    return E


def _chain_errors(mech, X, q, f0, rel_f, acc: Accuracy, norm, E: NDArray) -> bool:
    """The errors of the tool position, computed slice by slice as the mechanism streams the
    positions (``stream_positions``, a chain's fast path: the ``(m, k, 3)`` positions and
    their deviations are never stored whole, and the Euclidean norm runs in place on each
    cache-sized slice).  False (E untouched) for a mechanism without that path."""
    stream = getattr(mech, "stream_positions", None)
    if stream is None:
        return False
    rows = ["xyz".index(a) for a in mech.axes]
    plain = acc.blocks is None and acc.weights is None and not acc.per_axis and not rel_f.any()
    bound = float(acc.bound) if plain else 1.0

    def consume(a: int, b: int, c0: int, c1: int, P: NDArray) -> None:
        out = E[a:b, c0:c1]
        if not plain:
            out[...] = norm(_deviation(P[..., rows], f0[c0:c1], rel_f))
            return
        if E.ndim == 3:
            out = out[..., 0]
        D = P if rows == [0, 1, 2] else P[..., rows]
        np.subtract(D, f0[c0:c1], out=D)
        np.square(D, out=D)
        if len(rows) == 1:
            np.copyto(out, D[..., 0])
        else:
            np.add(D[..., 0], D[..., 1], out=out)
        for r in range(2, len(rows)):
            np.add(out, D[..., r], out=out)
        np.sqrt(out, out=out)  # ‖δp‖ / C, as Accuracy.norms: the sum in the same order
        np.divide(out, bound, out=out)

    return bool(stream(X, q, consume))
