"""The rounding of a per-robot statistical table that spends what rounding down left over.

Rounding every tolerance down onto its drawing step lowers the share of failing robots below
the target (787 ppm printed for 1,000 ppm on the PUMA example): the budget between is lost.
:func:`grow_rounded` spends it again, one drawing step at a time: of every step up that keeps
the Monte Carlo's 95 % upper bound within the target, the one that lets the fewest new robots
fail per unit of objective gained (the log-volume, or the cost saved), until no step up keeps
it.  The robots are those of :func:`~.robots.robot_rate` (the same draws), judged by
:class:`~.sample.RobotSample` over the few that can fail within the steps allowed: the count
of each trial is the whole sample's.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from decimal import Decimal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..box import setup
from ..problem import ToleranceProblem
from ..rounding import _ULPS, Step, _cells, _dec, _Ladder
from .distributions import ErrorDistribution
from .rate import clopper_pearson
from .sample import RobotSample

__all__ = ["GrowOptions", "Grown", "grow_rounded", "max_rejects"]

GROWTH = 1.06  # the sample's range: each tolerance up to 1.06× (or one step) above its floor


@dataclass(frozen=True)
class Grown:
    """A rounded table after :func:`grow_rounded`.

    Attributes
    ----------
    tolerances : ndarray
        The table (SI), every value on its step.
    texts : tuple of str
        As printed.
    steps : tuple of str
        The tolerances stepped up, in order (a group's members joined by ``+``).
    rejects, robots : int
        Failing robots of the sample before and after: ``rejects`` is the grown table's.
    before : int
        Failing robots of the rounded-down table.
    kept : int
        Robots the sample kept (those that can fail within the range).
    """

    tolerances: NDArray[np.float64]
    texts: tuple[str, ...]
    steps: tuple[str, ...]
    rejects: int
    robots: int
    before: int
    kept: int


def max_rejects(target: float, robots: int, level: float = 0.95) -> int:
    """The most rejects among ``robots`` whose Clopper–Pearson upper bound is within
    ``target`` (-1 when even none is).

    >>> max_rejects(1e-3, 1_000_000), max_rejects(1e-6, 1000)
    (938, -1)
    """
    if clopper_pearson(0, robots, level)[1] > target:
        return -1
    lo, hi = 0, robots  # upper(lo) ≤ target < upper(hi + 1), by bisection
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if clopper_pearson(mid, robots, level)[1] <= target else (lo, mid)
    return hi if clopper_pearson(hi, robots, level)[1] <= target else lo


@dataclass(frozen=True)
class GrowOptions:
    """How :func:`grow_rounded` judges its steps.

    Attributes
    ----------
    robots, seed : int
        The Monte Carlo's robots (those of :func:`~.robots.robot_rate` with that seed).
    slack : float or None
        With a sharper estimate (:mod:`.rare`): what it leaves between the rounded-down
        table and the target, relative to its estimate; the sample may let that share more
        of its robots fail instead of its own exact bound.
    verify : callable or None
        ``verify(table)``: that estimate's 95 % upper bound of a table.
    start_upper : float
        Its upper bound for the rounded-down table.
    per : {"robot", "pose"}
        What the target counts: the robots that fail at one pose or more, or (bounded
        errors per pose) the robots that fail at the worst pose.
    """

    robots: int = 1_000_000
    seed: int = 0
    slack: float | None = None
    verify: Callable[[NDArray], float] | None = None
    start_upper: float = 0.0
    per: str = "robot"


def grow_rounded(
    problem: ToleranceProblem,
    tolerances: ArrayLike,
    texts: tuple[str, ...],
    units: tuple[str, ...],
    target: float,
    distribution: ErrorDistribution,
    options: GrowOptions = GrowOptions(),
) -> Grown:
    """Step the rounded table ``tolerances`` (printed as ``texts`` in ``units``, on the
    problem's ``constraints.steps``) up while the share of robots failing at one pose or more
    keeps its 95 % upper bound within ``target`` (module docstring), each tolerance within
    :data:`GROWTH` × (or one step above) its rounded-down value: the range the sample
    screened, which rounding down leaves enough of (a table far below its target stops
    there).

    Bounds (``maximum``), groups (stepped together) and fixed values are kept.  With a
    sharper estimate (``options``: its ``slack`` and ``verify``) that estimate judges the
    grown table: past the target, the greedy runs again with the room scaled down, and at
    last the longest run of the steps within the target is kept (by bisection).

    Examples
    --------
    >>> import numpy as np
    >>> from mechtol import ToleranceProblem
    >>> from mechtol.tolerancing.statistical import ErrorDistribution
    >>> J = np.random.default_rng(0).normal(size=(8, 3, 3))
    >>> p = ToleranceProblem.of(J, 1e-3)
    >>> g = grow_rounded(p, [2e-4] * 3, ("200 um",) * 3, ("um",) * 3, 1e-2,
    ...                  ErrorDistribution("normal"), GrowOptions(robots=100_000))
    >>> g.before < g.rejects <= max_rejects(1e-2, 100_000), len(g.steps) > 0
    (True, True)
    """
    d = problem.check_tolerances(tolerances)
    st = setup(problem)
    names = problem.names
    steps = list(problem.constraints.steps or [None] * len(d))
    cells = [np.array(c) for c in _cells(problem.constraints.groups, names, units, steps, {})]
    ladders: dict[int, tuple[_Ladder, Decimal]] = {}
    high = d.copy()
    for c in cells:
        i = int(c[0])
        if any(int(j) in st.fixed for j in c):
            continue
        lad = _Ladder(steps[i] or Step(), units[i], float(problem.nominal[i]))
        v = lad.floor(_dec(d[i]) / _dec(lad.scale) * (1 + _ULPS))
        up = None if v is None else lad.above(v)
        if v is None or up is None:
            continue
        ladders[i] = (lad, v)
        high[c] = min(float(st.hi[c].min()), max(GROWTH * d[i], lad.si(up)))
    o = options
    robots, verify, start_upper = o.robots, o.verify, o.start_upper
    sample = RobotSample(problem, d, high, distribution, robots=robots, seed=o.seed)
    sample.per = o.per
    before = sample.failing()
    limit = max_rejects(target, robots) if o.slack is None else int(before * (1 + o.slack))
    run = _Run(st, problem, sample, ladders, high)
    live = [c for c in cells if int(c[0]) in ladders]
    history = run.greedy(live, limit)
    for _ in range(ATTEMPTS if verify is not None else 0):
        up = verify(run.table(history))
        if up <= target or len(history) == 0:
            break
        # the sample's count and the sharper estimate disagree on the steps' cost: the
        # count's room scaled down by how far the estimate went past the target, again
        now = run.sample.failing(run.table(history))
        limit = before + int((now - before) * (target - start_upper) / max(up - start_upper,
                                                                            1e-300))
        history = run.greedy(live, limit)
    keep = len(history) if verify is None else _verified(
        lambda n: verify(run.table(history[:n])) <= target, len(history))  # fmt: skip
    history = history[:keep]
    t, out = run.table(history), list(texts)
    for c, _, text in history:
        for j in c:
            out[j] = text
    t.setflags(write=False)
    grown = tuple("+".join(names[j] for j in c) for c, _, _ in history)
    return Grown(t, tuple(out), grown, sample.failing(t), robots, before, sample.kept)


ATTEMPTS = 3  # greedy runs at most, when the sharper estimate refuses the sample's steps


class _Run:
    """The greedy steps up of one rounding (:func:`grow_rounded`), from the rounded-down
    table each time."""

    def __init__(self, st, problem, sample: RobotSample, ladders, high) -> None:
        self.st, self.problem, self.sample, self.high = st, problem, sample, high
        self.ladders = ladders
        self.start = sample.current.copy()
        self.errors = [b.E for b in sample.blocks]

    def table(self, history) -> NDArray:
        t = self.start.copy()
        for c, value, _ in history:
            t[c] = value
        return t

    def greedy(self, cells, limit: int) -> list[tuple[NDArray, float, str]]:
        """Steps up, each the one with the fewest new failing robots per objective gained,
        while the count stays within ``limit``."""
        s = self.sample
        s.current = self.start.copy()
        for b, E in zip(s.blocks, self.errors):
            b.E = E
        at = {int(c[0]): self.ladders[int(c[0])][1] for c in cells}
        live = {int(c[0]): c for c in cells}
        now, history = s.failing(), []
        while now <= limit and live:
            best = None
            for i, c in list(live.items()):
                lad = self.ladders[i][0]
                up = lad.above(at[i])
                value = None if up is None else lad.si(up)
                if value is None or value > self.high[i] * (1 + 1e-12):
                    del live[i]
                    continue
                gain = _gain(self.st, self.problem, s.current, c, value)
                n, errors = s.trial(c, np.full(len(c), value))
                if n > limit or gain <= 0:
                    del live[i]  # more steps elsewhere only let more robots fail
                    continue
                score = ((n - now) / gain, -gain)
                if best is None or score < best[0]:
                    best = (score, i, c, up, value, n, errors)
            if best is None:
                break
            _, i, c, up, value, now, errors = best
            s.accept(c, np.full(len(c), value), errors)
            at[i] = up
            history.append((c, value, self.ladders[i][0].text(up)))
        return history


def _verified(ok, steps: int) -> int:
    """The most of ``steps`` for which ``ok(n)`` holds (``ok(0)`` does: bisection)."""
    if steps == 0 or ok(steps):
        return steps
    lo, hi = 0, steps
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def _gain(st, problem: ToleranceProblem, current: NDArray, cell: NDArray, value: float) -> float:
    """What a step of ``cell`` to ``value`` gains: log-volume (weighted), or cost saved."""
    cost = problem.constraints.cost
    if cost is None:
        return float(np.sum(st.weights[cell] * np.log(value / current[cell])))
    t = current.copy()
    t[cell] = value
    return float(cost.cost(current) - cost.cost(t))
