"""``certify``: a tolerance table against the full model over every pose of a region.

Branch and bound over the region (:mod:`mechtol.certification.bounds` gives each sub-box a
rigorous upper bound and full-model samples): sub-boxes whose bound exceeds ``C`` while no
sample does are bisected, round by round and the largest bounds first, until every bound
is within ``C`` (``certified``), a sample exceeds it (``violated``: the pose and corner are
re-evaluated with the mechanism's own performance function), or the box or time budget
runs out (``undecided``).  A round's sub-boxes are cut into fixed chunks that run on any
:class:`concurrent.futures.Executor` (Dask included) and are gathered in order, so every
executor gives the serial answer.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import dataclass, field, replace
from typing import Literal, TypedDict, Unpack

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validation import finite_array, finite_vector, positive_scalar
from ..errors import InputError
from ..kinematics.closedloop import LoopMechanism
from ..kinematics.mechanism import ChainMechanism
from ..tolerancing.accuracy import Accuracy
from ..tolerancing.calibration import CalibratedChain
from ..tolerancing.corners import all_corners
from ..tolerancing.problem import ToleranceProblem
from .arcs import corner_products, evaluate_chain_boxes
from .bounds import ChainBounds, full_errors, invariant_joints, linear_errors
from .closed import LoopBounds, absolute, evaluate_loop_boxes, loop_error
from .region import Region

__all__ = ["VERDICTS", "Certificate", "certify"]

Verdict = Literal["certified", "violated", "undecided"]
#: The verdicts, once: the bound holds, a counterexample was found, the budget ran out.
VERDICTS: tuple[str, ...] = ("certified", "violated", "undecided")
EXCEEDING = 16  # poses above C kept for a re-synthesis
BATCH = 4096  # sub-boxes bisected per round, the largest bounds first
# sub-boxes per task at most (the partition depends on the round's boxes only, never on the
# executor: the answer is the serial one); a chain's sub-box costs up to 6^d corner searches
# (eq. 4), so its tasks are smaller, and small enough that two workers end a round together:
# at most CHAIN_PRODUCTS corner products a task (16 sub-boxes of 4^6, one of 6^6)
CHUNK, CHAIN_CHUNK, CHAIN_PRODUCTS = 256, 16, 1 << 16


@dataclass(frozen=True, repr=False)
class Certificate:
    """The answer of :func:`certify`.

    Attributes
    ----------
    verdict : {"certified", "violated", "undecided"}
        ``certified``: ``bound ≤ C``; ``violated``: the full model exceeds ``C`` at
        ``pose`` with ``corner``; ``undecided``: neither within the budget.
    bound : float
        Rigorous upper bound of the worst full-model error over the region and the whole
        tolerance box (m; the largest sub-box bound, rounding margin included).
    sampled_worst : float
        The largest full-model error found at a pose and corner (m).
    requirement : float
        ``C`` (m).
    pose : ndarray, shape (dof,)
        Joint values of ``sampled_worst`` (rad, m).
    corner : ndarray of int8, shape (l,)
        Its corner of the tolerance box (±1 per variable).
    boxes : int
        Sub-boxes evaluated.
    time : float
        Wall time (s).
    names, units : tuple of str
        The toleranced variables and the units of their tolerances.
    tolerances : ndarray, shape (l,)
        The table certified, as given (SI; δv/v for a loop's relative variables, whose
        ``units`` are ``"1"``).
    region : Region
        The region of poses.
    exceeding : ndarray, shape (k, dof)
        Distinct poses sampled where the full model exceeds ``C`` (worst first, at most
        :data:`EXCEEDING`): the poses a synthesis should add.
    model : str
        What ``bound`` bounds: ``"full model"``, or for a calibrated robot ``"linear
        calibration model"`` (its residual ``J(q) T (δ, ε)``, exact in the joints).
    assembly : ndarray or None
        A closed loop's output ``X`` at the region's centre: the assembly mode certified (the
        branch through it; which one depends on the mechanism's poses and guesses, so the
        certificate says it).  None for a chain.
    covered : float
        The share of the region's volume (over its varying joints) whose sub-boxes' bounds
        are within ``C``: 1 when ``certified``; for ``undecided``, what the budget covered
        (comparable between serial and parallel runs, whose sub-boxes differ in number).
    local_bound : float or None
        ``violated`` (a serial chain): a rigorous upper bound of the worst error over the
        sub-box around ``pose`` (1/16 of each joint's range), refined to within 1 % of the
        worst found there as far as the budget allows (m): how far beyond ``C`` the table
        goes near the counterexample.  None otherwise.
    full_model_worst : float or None
        A calibrated robot's full model (its calibration simulated, see
        :class:`~mechtol.tolerancing.calibration.CalibratedChain`) at ``pose`` (m): the
        worst robot found from the linear model's worst corner, with every sign of the
        identified deviations (the linear model cancels them: their second-order effect is
        searched here, not bounded) and single flips; ``corner`` is that robot's.  None
        otherwise.  A calibrated table is ``violated`` when this or ``sampled_worst`` (its
        linear model) exceeds ``C``, and ``certified`` when ``bound`` and this are within
        ``C``.
    """

    verdict: Verdict
    bound: float
    sampled_worst: float
    requirement: float
    pose: NDArray[np.float64] = field(repr=False)
    corner: NDArray[np.int8] = field(repr=False)
    boxes: int
    time: float
    names: tuple[str, ...]
    units: tuple[str, ...]
    tolerances: NDArray[np.float64] = field(repr=False)
    region: Region = field(repr=False)
    exceeding: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0)), repr=False)
    model: str = "full model"
    full_model_worst: float | None = None
    local_bound: float | None = None
    covered: float = 0.0
    assembly: NDArray[np.float64] | None = field(default=None, repr=False)

    @property
    def certified(self) -> bool:
        """The bound holds over the whole region."""
        return self.verdict == "certified"

    @property
    def counterexample(self) -> dict[str, object] | None:
        """``{"pose", "corner", "error_m"}`` of a violation (SI), None otherwise."""
        if self.verdict != "violated":
            return None
        err = self.sampled_worst if self.full_model_worst is None else max(
            self.sampled_worst, self.full_model_worst)
        return {"pose": self.pose.tolist(), "corner": self.corner.tolist(),
                "error_m": err}  # fmt: skip

    @property
    def gap(self) -> float:
        """``bound / sampled_worst − 1``: how tight the bound is."""
        return self.bound / self.sampled_worst - 1.0 if self.sampled_worst > 0 else np.inf

    def to_dict(self) -> dict[str, object]:
        """The JSON document of ``mechtol certify`` (lengths in m, poses in rad or m)."""
        doc = {"verdict": self.verdict, "model": self.model, "bound_m": self.bound,
               "sampled_worst_m": self.sampled_worst, "counterexample": self.counterexample,
               "covered": self.covered, "boxes": self.boxes, "time_s": self.time}  # fmt: skip
        if self.full_model_worst is not None:
            doc["full_model_worst_m"] = self.full_model_worst
        if self.local_bound is not None:
            doc["local_bound_m"] = self.local_bound
        if self.assembly is not None:
            doc["assembly_at_center"] = self.assembly.tolist()
        return doc

    def __repr__(self) -> str:
        return (f"Certificate({self.verdict}: bound {self.bound:.6g} m, sampled worst "
                f"{self.sampled_worst:.6g} m, C = {self.requirement:.6g} m; {self.boxes} "
                f"boxes, {self.time:.2f} s)")  # fmt: skip

    def _repr_html_(self) -> str:
        from .._html import html_table

        rows = [("verdict", self.verdict),
                ("upper bound of the worst error", f"{self.bound:.6g} m"),
                ("worst error found", f"{self.sampled_worst:.6g} m"),
                ("requirement C", f"{self.requirement:.6g} m"), ("sub-boxes", self.boxes)]
        return html_table("certificate over the region", ("quantity", "value"), rows)


def _mechanism(source) -> ChainMechanism | LoopMechanism | CalibratedChain:
    mech = source.mechanism if isinstance(source, ToleranceProblem) else source
    if not isinstance(mech, (ChainMechanism, LoopMechanism, CalibratedChain)):
        raise InputError(f"certify takes a serial ChainMechanism or a LoopMechanism (or a "
                         f"problem built from one, calibrated or not), got "
                         f"{type(mech).__name__}")  # fmt: skip
    if isinstance(mech, LoopMechanism):
        from ..models.legs_enclosed import enclosed

        mech = enclosed(mech)  # a platform on legs as certify encloses it; others as given
    if isinstance(mech, LoopMechanism) and not getattr(mech.closure, "encloses", True):
        why = getattr(mech.closure, "why_not_enclosed", "is not written for enclosures")
        raise InputError(f"certify: {mech.name}: its closure {why}; "
                         "validate the table at sampled poses (mechtol validate)")  # fmt: skip
    if getattr(mech, "orientation_scale", None) is not None:
        raise InputError(f"certify bounds the position error only; orientation_scale="
                         f"{mech.orientation_scale!r} adds orientation rows: build the "
                         "mechanism without it")  # fmt: skip
    return mech


def _requirement(source, bound) -> Accuracy:
    if bound is None:
        if not isinstance(source, ToleranceProblem):
            raise InputError("give the accuracy bound C (m), or a ToleranceProblem that has it")
        return source.accuracy
    return Accuracy.of(bound)


def _tolerances(tolerances, l: int) -> NDArray:
    d = finite_vector(getattr(tolerances, "tolerances", tolerances), "tolerances", l)
    if np.any(d < 0):
        raise InputError(f"tolerances must be >= 0, got {d.tolist()}")
    return d


def _reduced(region: Region, fixed: tuple[int, ...]) -> Region:
    """The region with the joints that cannot change the norm fixed at their low end."""
    if not fixed:
        return region
    hi = region.hi.copy()
    hi[list(fixed)] = region.lo[list(fixed)]
    return Region(region.lo, hi)


def _setup(source, tolerances, region, bound):
    mech = _mechanism(source)
    acc = _requirement(source, bound)
    if acc.per_axis or acc.blocks is not None:
        raise InputError("certify bounds one Euclidean (or weighted) norm; a per-axis "
                         "accuracy or separate bounds are not supported")  # fmt: skip
    if not isinstance(region, Region):
        raise InputError(f"region must be a Region, got {type(region).__name__}")
    if isinstance(mech, LoopMechanism):
        region.check(mech.poses.values.shape[1])
        d = _tolerances(tolerances, len(mech.variables))
        b = LoopBounds.build(mech, absolute(mech, d), region, acc.weights, float(acc.bound))
        return mech, b, float(acc.bound), region, d
    region.check(mech.chain.dof)
    if isinstance(mech, CalibratedChain):
        d = _tolerances(tolerances, len(mech.variables))
        b, region = _calibrated_bounds(mech, d, region, acc)
        return mech, b, float(acc.bound), region, d
    names = list(mech.variables_map.values())
    d = _tolerances(tolerances, len(names))
    rows = mech._rows
    region = _reduced(region, invariant_joints(mech.chain, names, rows, acc.weights))
    b = ChainBounds.build(mech.chain, names, rows, d, region, acc.weights)
    return mech, b, float(acc.bound), region, d


def _calibrated_bounds(mech: CalibratedChain, d: NDArray, region: Region, acc: Accuracy):
    """The residual of the calibrated robot, ``J(q) T (δ, ε)``, over the contributors that
    move it (an identified deviation cancels: its column of ``T`` is zero), their widths
    the table's tolerances and the noise bounds."""
    base = mech.base
    if base.orientation_scale is not None:
        raise InputError("certify bounds the position error only; build the task mechanism "
                         "without orientation_scale")  # fmt: skip
    names = list(base.variables_map.values())
    noise, given = mech.calibration.bounds(), d[len(names) :]
    if not np.allclose(given, noise, rtol=1e-9, atol=0):  # T weighs by the declared noise
        k = int(np.argmax(np.abs(given - noise)))
        raise InputError(f"tolerances: {mech.variables[len(names) + k].name} = {given[k]:.6g} "
                         f"differs from the calibration's noise bound {noise[k]:.6g} (the "
                         "identification weighs each coordinate by it): give the declared "
                         "noise")  # fmt: skip
    T = mech.mixing()
    live = np.any(T != 0, axis=0)
    region = _reduced(region, invariant_joints(base.chain, names, base._rows, acc.weights))
    b = ChainBounds.build(base.chain, names, base._rows, d[: len(names)], region, acc.weights,
                          mix=T[:, live], widths=d[live])  # fmt: skip
    return b, region


def _run(b, lo: NDArray, hi: NDArray, state: NDArray, executor: Executor | None,
         deadline: float, enough: float | None = None):  # fmt: skip
    """Evaluate the sub-boxes in fixed chunks, on ``executor`` or here, in order; here, the
    chunks after ``deadline`` are left (the result is the evaluated prefix).  ``enough``: a
    chain's bound that makes a sub-box a leaf (it is not tightened below it)."""
    k = CHUNK if isinstance(b, LoopBounds) else max(1, min(
        CHAIN_CHUNK, CHAIN_PRODUCTS // corner_products(b, lo, hi)))  # fmt: skip
    count = max(min(len(lo), 2), -(-len(lo) // k))  # two at least: early rounds spread too
    k = max(1, -(-len(lo) // count))  # equal chunks, no short last one
    parts = [(b, lo[i : i + k], hi[i : i + k], state[i : i + k], enough)
             for i in range(0, len(lo), k)]  # fmt: skip
    if executor is None or len(parts) == 1:
        res = []
        for p in parts:
            if res and time.perf_counter() > deadline:
                break
            res.append(_task(p))
    else:
        futures = [executor.submit(_task, p) for p in parts]
        res = [f.result() for f in futures]
    out = tuple(np.concatenate([getattr(r, k) for r in res]) for k in
                ("upper", "lower", "pose", "corner", "split"))  # fmt: skip
    kids = [r.state if r.state is not None else np.zeros((len(r.upper), 0)) for r in res]
    return (*out, np.concatenate(kids))


def _task(part):
    """One chunk (module level: processes and Dask can run it)."""
    b, lo, hi, state, enough = part
    if isinstance(b, LoopBounds):
        return evaluate_loop_boxes(b, lo, hi, state, enough=enough)
    return evaluate_chain_boxes(b, lo, hi, enough)


class Budget(TypedDict, total=False):
    """:func:`certify`'s budget keywords (see its parameters)."""

    max_boxes: int
    time_budget: float
    executor: Executor | None
    progress: Callable[[dict], None] | None


def certify(
    source,
    tolerances: ArrayLike,
    region: Region,
    bound: float | Accuracy | None = None,
    *,
    rtol: float | None = None,
    seeds: tuple[ArrayLike, ArrayLike] | None = None,
    **given: Unpack[Budget],
) -> Certificate:
    """Certify a tolerance table over every pose of ``region`` under the full model.

    Parameters
    ----------
    source : ChainMechanism, LoopMechanism or ToleranceProblem
        The serial chain (position outputs), the closed loop (its output rows, every
        dimension toleranced; its poses select the assembly mode, see docs/certify.md), or
        a problem built from one (its accuracy is the default ``bound``; its poses are not
        used).
    tolerances : array_like or ToleranceBox
        Half-widths Δ of the variables (SI).
    region : Region
        The joint box (a loop's actuated coordinates), SI.
    bound : float or Accuracy, optional
        The requirement ``‖W δf‖ ≤ C`` (m); optional for a problem.
    rtol : float, optional
        Also refine until ``bound ≤ (1 + rtol) × sampled_worst`` (a tight worst case, not only
        a verdict).
    seeds : (poses, corners), optional
        A serial chain's poses ``(k, dof)`` in the region and corners ``(k, l)`` (±1) whose
        full-model errors count as samples from the start, e.g. what
        :func:`~mechtol.certification.search_worst` found: one above ``C`` makes the verdict
        ``violated`` at once, where the sub-boxes' own samples may need many rounds.
    max_boxes : int
        Sub-boxes to evaluate at most (default 200,000).
    time_budget : float
        Seconds (default 120); checked between rounds and, in a serial run, between chunks
        (a sub-box not evaluated in time keeps its parent's bound: the answer stays
        rigorous).
    executor : concurrent.futures.Executor, optional
        Runs the chunks of sub-boxes (a Dask client's ``get_executor()`` too); the answer is
        the serial one.
    progress : callable, optional
        Called after each round with ``{"boxes", "bound", "worst", "covered", "elapsed",
        "budget"}`` (SI, s): the sub-boxes so far, the bound now, the worst sample, the share
        of the region within C, the time used and the budget.

    Returns
    -------
    Certificate

    Examples
    --------
    >>> from mechtol import ChainMechanism, Poses
    >>> from mechtol.kinematics.chains import Chain, DHRow
    >>> arm = ChainMechanism(Chain.from_dh([DHRow(a=0.5), DHRow(a=0.3)]),
    ...                      {"a1": "a1", "a2": "a2"}, Poses([[0.0, 0.0]]), axes="xy")
    >>> region = Region.of([[0, 90], [20, 120]], angle_unit="deg")
    >>> c = certify(arm, [5e-6, 5e-6], region, 10e-6)
    >>> c.verdict, round(c.sampled_worst * 1e6, 4)  # 5 µm · √(2 + 2 cos 20°) = 9.8481 µm
    ('certified', 9.8481)
    >>> bool(c.sampled_worst <= c.bound < 10e-6)
    True
    """
    t0 = time.perf_counter()
    unknown = sorted(set(given) - set(Budget.__annotations__))
    if unknown:
        raise TypeError(f"certify() got an unexpected keyword argument {unknown[0]!r}")
    max_boxes, time_budget = given.get("max_boxes", 200_000), given.get("time_budget", 120.0)
    executor, progress = given.get("executor"), given.get("progress")
    mech, b, C, reduced, table = _setup(source, tolerances, region, bound)
    if rtol is not None:
        rtol = positive_scalar(rtol, "rtol")
    if isinstance(max_boxes, bool) or int(max_boxes) != max_boxes or max_boxes < 1:
        raise InputError(f"max_boxes must be a positive integer, got {max_boxes!r}")
    time_budget = positive_scalar(time_budget, "time_budget")
    run = _Limits(int(max_boxes), time_budget, executor, progress)
    state = _branch_and_bound(b, reduced, C, rtol, run, t0, _seeds(seeds, b, region))
    local = _local_bound(b, reduced, C, state, time_budget, executor, t0)
    if local is not None and local["best"]["error"] > state["best"]["error"]:
        state["best"] = local["best"]  # a worse counterexample, found beside the first
    bound = None if local is None else local["bound"]
    return replace(_certificate(mech, b, region, C, state, t0, table), local_bound=bound)


LOCAL = 1 / 16  # of each joint's range: the sub-box a violation's tight bound covers
LOCAL_BUDGET = 10.0  # s at most, within the budget left


def _local_bound(b, region: Region, C: float, state: dict, budget: float, executor,
                 t0: float) -> dict | None:  # fmt: skip
    """A chain's violation: a tight rigorous bound over the sub-box around the
    counterexample (``LOCAL`` of each range), refined to within 1 % of its worst found as far
    as the budget allows — how far beyond C the table goes there (the region's bound, cut
    short by the violation, is a coarse first one); its state (bound and best sample)."""
    if isinstance(b, LoopBounds) or state["best"]["error"] <= C:
        return None
    p, h = np.asarray(state["best"]["pose"], float), (region.hi - region.lo) * LOCAL / 2
    sub = Region(np.maximum(region.lo, p - h), np.minimum(region.hi, p + h))
    left = min(LOCAL_BUDGET, budget - (time.perf_counter() - t0))
    if left <= 0:
        return None
    return _branch_and_bound(b, sub, np.inf, 0.01, _Limits(20_000, left, executor),
                             time.perf_counter())  # fmt: skip


@dataclass(frozen=True)
class _Limits:
    """What a branch and bound may spend, where it runs, whom it tells."""

    max_boxes: int
    budget: float
    executor: Executor | None = None
    progress: Callable[[dict], None] | None = None


def _seeds(seeds, b, region: Region) -> tuple[NDArray, NDArray] | None:
    """The seeds' poses and corners, checked: a serial chain's, in the region."""
    if seeds is None:
        return None
    if not isinstance(b, ChainBounds) or b.mix is not None:
        raise InputError("seeds are taken for a serial chain's full model only (not a loop's "
                         "or a calibrated robot's)")  # fmt: skip
    if not isinstance(seeds, tuple | list) or len(seeds) != 2 or any(x is None for x in seeds):
        raise InputError(f"seeds must be a pair (poses, corners) of arrays, got "
                         f"{type(seeds).__name__}")  # fmt: skip
    try:
        P, S = (np.atleast_2d(np.asarray(x, dtype=float)) for x in seeds)
    except (TypeError, ValueError):
        raise InputError("seeds: poses and corners must be numbers") from None
    if P.size == 0 and S.size == 0:
        return None
    P = finite_array(P, "seeds poses", 2)
    if P.shape[1] != region.dof or S.shape != (len(P), len(b.names)):
        raise InputError(f"seeds must be poses (k, {region.dof}) and corners (k, "
                         f"{len(b.names)}), got {P.shape} and {S.shape}")  # fmt: skip
    if not np.all(np.abs(S) == 1) or np.any((P < region.lo) | (P > region.hi)):
        raise InputError("seeds: every corner entry must be ±1 and every pose in the region")
    return P, S.astype(np.int8)


def _branch_and_bound(b, region, C, rtol, run: _Limits, t0: float, seeds=None) -> dict:
    """Rounds of bisection, the largest bounds first (the seeds' full-model errors samples
    from the start); returns the leaves' largest bound and the best sample."""
    max_boxes, budget, executor, progress = run.max_boxes, run.budget, run.executor, run.progress
    lo, hi, parent = region.lo[None].copy(), region.hi[None].copy(), np.array([np.inf])
    state = b.root_state() if isinstance(b, LoopBounds) else np.zeros((1, 0))
    active = {"lo": lo[:0], "hi": hi[:0], "up": np.zeros(0), "split": np.zeros(0, int),
              "state": state[:0]}  # fmt: skip
    done = [np.zeros(0)]  # bounds of the leaves that need no more work
    best = {"error": -1.0, "pose": region.center, "corner": None, "exceeding": None}
    if seeds is not None:  # the invariant joints to the region's fixed values: same error
        P, S = np.clip(seeds[0], region.lo, region.hi), seeds[1]
        _update(best, full_errors(b, P, S), P, S, C)
    boxes, stopped, covered = 0, False, 0.0
    while True:
        enough = _leaf_bound(C, rtol, best["error"])
        up, low, pose, corner, split, kids = _run(b, lo, hi, state, executor, t0 + budget,
                                                  enough)  # fmt: skip
        up = np.minimum(up, parent[: len(up)])  # a parent's bound holds in its halves too
        boxes += len(up)
        if len(up) < len(lo):  # out of time within the round: the parents' bounds hold
            stopped = True
            done.append(parent[len(up) :])
            covered += _share(lo[len(up) :], hi[len(up) :], parent[len(up) :] <= C, region)
        _update(best, low, pose, corner, C)
        new = {"lo": lo[: len(up)], "hi": hi[: len(up)], "up": up, "split": split,
               "state": kids}  # fmt: skip
        active = {k: np.concatenate([active[k], new[k]]) for k in active}
        need = _needs_split(active, C, rtol, best["error"])
        done.append(active["up"][~need])
        covered += _share(active["lo"][~need], active["hi"][~need], active["up"][~need] <= C,
                          region)  # fmt: skip
        active = {k: v[need] for k, v in active.items()}
        if progress is not None:
            now = max(float(np.concatenate(done).max(initial=0.0)),
                      float(active["up"].max(initial=0.0)))  # fmt: skip
            progress({"boxes": boxes, "bound": now, "worst": best["error"],
                      "covered": min(covered, 1.0), "elapsed": time.perf_counter() - t0,
                      "budget": budget})  # fmt: skip
        room = min((max_boxes - boxes) // 2, BATCH)
        if rtol is not None and best["error"] <= C:  # the verdict first, then the tight bound
            room = min(room, int(np.count_nonzero(active["up"] > C)) or room)
        if stopped or not need.any() or room < 1 or time.perf_counter() - t0 > budget:
            stopped |= bool(need.any())
            break
        order = np.argsort(-active["up"], kind="stable")
        take, keep = order[:room], order[room:]
        lo, hi = _bisect(active["lo"][take], active["hi"][take], active["split"][take])
        parent = np.tile(active["up"][take], 2)
        state = np.tile(active["state"][take], (2, 1))
        active = {k: v[keep] for k, v in active.items()}
    done.append(active["up"])
    covered += _share(active["lo"], active["hi"], active["up"] <= C, region)
    exceeding = best["exceeding"] if best["exceeding"] is not None else np.zeros((0, region.dof))
    return {"bound": float(np.concatenate(done).max()), "best": best, "boxes": boxes,
            "stopped": stopped, "exceeding": exceeding,
            "covered": min(covered, 1.0)}  # fmt: skip


def _share(lo: NDArray, hi: NDArray, within: NDArray, region: Region) -> float:
    """The share of the region's volume (over its varying joints) of the boxes ``within``."""
    var = region.varying
    if not within.any():
        return 0.0
    if not var:
        return 1.0
    width = (region.hi - region.lo)[list(var)]
    return float(np.prod((hi[within][:, var] - lo[within][:, var]) / width, axis=1).sum())


def _update(best: dict, low, pose, corner, C: float) -> None:
    """The best sample so far, and the first round's poses above ``C``."""
    k = int(np.argmax(low))
    if low[k] > best["error"]:
        best.update(error=float(low[k]), pose=pose[k], corner=corner[k])
    over = np.flatnonzero(low > C)
    if over.size and best["exceeding"] is None:
        best["exceeding"] = pose[over[np.argsort(-low[over], kind="stable")][:EXCEEDING]]


def _leaf_bound(C: float, rtol, worst: float) -> float:
    """The bound within which a sub-box needs no split (:func:`_needs_split`): ``C`` while no
    sample exceeds it, and with ``rtol`` ``(1 + rtol)`` × the best sample (−∞ before one)."""
    out = C if worst <= C else np.inf
    if rtol is not None:
        out = min(out, (1 + rtol) * worst if worst >= 0 else -np.inf)
    return float(out)


def _needs_split(active: dict, C: float, rtol, worst: float) -> NDArray[np.bool_]:
    """Bound above ``C`` while no sample is (with ``rtol``: or above ``(1 + rtol)`` × the best
    sample), and still splittable."""
    up = active["up"]
    need = up > C if worst <= C else np.zeros(len(up), bool)
    if rtol is not None:
        need |= up > (1 + rtol) * worst
    rows = np.arange(len(up))
    return need & (active["hi"][rows, active["split"]] > active["lo"][rows, active["split"]])


def _bisect(lo: NDArray, hi: NDArray, dim: NDArray) -> tuple[NDArray, NDArray]:
    """Both halves of every box along its ``dim`` (lower halves first, then upper)."""
    rows = np.arange(len(lo))
    mid = (lo[rows, dim] + hi[rows, dim]) / 2
    hi1, lo2 = hi.copy(), lo.copy()
    hi1[rows, dim] = mid
    lo2[rows, dim] = mid
    return np.concatenate([lo, lo2]), np.concatenate([hi1, hi])


def _full_corner(mech, b, corner) -> NDArray[np.int8]:
    """A calibrated robot's corner over every contributor (the cancelled ones +1)."""
    if not isinstance(mech, CalibratedChain):
        return corner
    live = np.any(mech.mixing() != 0, axis=0)
    full = np.ones(len(live), np.int8)
    full[live] = corner
    return full


def _full_model_error(mech: ChainMechanism, b: ChainBounds, pose, corner) -> float:
    """The violation re-evaluated with the mechanism's own performance function (a loop's
    by continuation from the region's centre, in its assembly mode; a calibrated robot's
    linear model, the one bounded, at the pose itself)."""
    if isinstance(b, LoopBounds):
        return loop_error(b, pose, corner)
    if b.mix is not None:
        q = np.asarray(pose, dtype=float)[None]
        return float(linear_errors(b, q, np.asarray(corner, float)[None])[0])
    x0 = np.array([v.nominal for v in mech.variables])
    q = np.asarray(pose, dtype=float)[None]
    f0 = mech.performance(x0, np.zeros(0), q)
    f1 = mech.performance(x0 + corner * b.tolerances, np.zeros(0), q)
    return float(np.linalg.norm((f1 - f0) @ b.weights.T, axis=1)[0])


def _names(mech, b) -> tuple[str, ...]:
    if isinstance(mech, CalibratedChain):
        return tuple(v.name for v in mech.variables)
    return b.names if isinstance(b, LoopBounds) else tuple(mech.variables_map)


def _calibrated_errors(mech: CalibratedChain, b: ChainBounds, pose, corners, table) -> NDArray:
    """The robots of ``corners`` (deviations and noise), each calibration simulated with the
    full model, at ``pose``: (k,) m, weighted."""
    x0 = np.array([v.nominal for v in mech.variables])
    q = np.asarray(pose, dtype=float)[None]
    f = mech.performance_batch(x0 + corners * table, np.zeros(0), q)[:, 0]
    f0 = mech.base.performance(x0[: len(mech.names)], np.zeros(0), q)
    return np.linalg.norm((f - f0) @ b.weights.T, axis=1)


IDENTIFIED_SIGNS = 10  # identified parameters whose signs are all tried (2^10 robots)


def _calibrated_worst(mech: CalibratedChain, b: ChainBounds, pose, corner,
                      table) -> tuple[float, NDArray[np.int8]]:  # fmt: skip
    """The full model's worst robot near the linear model's at ``pose``: the identified
    deviations (which the linear model cancels, so their signs are its blind spot) over all
    their signs (the largest first when there are many), then single flips of any sign
    while the error grows; (error, corner)."""
    S = [mech.names.index(n) for n in mech.calibration.identify]
    S = sorted(S, key=lambda j: -table[j])[:IDENTIFIED_SIGNS]
    signs = all_corners(len(S)) if S else np.zeros((1, 0), np.int8)
    cand = np.repeat(corner[None], len(signs), axis=0)
    cand[:, S] = signs
    e = _calibrated_errors(mech, b, pose, cand, table)
    best, err = cand[int(np.argmax(e))].copy(), float(e.max())
    live = np.flatnonzero(table > 0)
    for _ in range(4):  # a few sweeps of single flips
        trial = np.repeat(best[None], len(live), axis=0)
        trial[np.arange(len(live)), live] *= -1
        e = _calibrated_errors(mech, b, pose, trial, table)
        if e.max() <= err:
            break
        best, err = trial[int(np.argmax(e))].copy(), float(e.max())
    return err, best.astype(np.int8)


def _certificate(mech, b, region, C, state, t0, table) -> Certificate:
    best = state["best"]
    width = len(b.corner_widths) if isinstance(b, ChainBounds) else len(b.names)
    corner = best["corner"] if best["corner"] is not None else np.ones(width, np.int8)
    err = _full_model_error(mech, b, best["pose"], corner)
    corner = _full_corner(mech, b, np.asarray(corner, np.int8))
    full = None
    if isinstance(mech, CalibratedChain):  # what the robots near the worst found really do
        full, corner = _calibrated_worst(mech, b, best["pose"], corner, table)
    # a calibrated robot's table fails when its linear model (the one bounded) or its full
    # model exceeds C at the worst found: either is a robot of the box beyond C
    real = err if full is None else max(err, full)
    if state["bound"] <= C and real <= C:
        verdict = "certified"
    elif real > C:
        verdict = "violated"
    else:
        verdict = "undecided"
    units = tuple("1" if v.variation == "relative" else v.unit for v in mech.variables)
    model = "full model" if full is None else "linear calibration model"
    return Certificate(verdict, state["bound"], err, C, np.asarray(best["pose"], float),
                       corner, state["boxes"], time.perf_counter() - t0, _names(mech, b), units,
                       table, region, state["exceeding"], model, full,
                       covered=state["covered"],
                       assembly=b.root.copy() if isinstance(b, LoopBounds) else None)  # fmt: skip
