"""The share of robots that fail somewhere: the yield a production manager reads.

A robot is built once: its errors ``δ`` are the same at every task pose, so it fails when
``max_k ‖M_k δ‖ > 1`` — at one pose or more.  The per-pose rates ``r_k`` of
:func:`~.rate.reject_rate` bound that share on both sides (certified, for the linearised
model): ``max_k r_k ≤ P(robot fails) ≤ Σ_k r_k`` (the worst pose alone; the union bound).
Between the two lies a factor of up to the number of poses, so :func:`robot_rate` also
estimates it by a Monte Carlo of the linearised model — every sampled robot judged at every
pose, in the declared distribution — with its exact (Clopper–Pearson) interval.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...errors import InputError
from ..box import setup
from ..problem import ToleranceProblem
from .distributions import ErrorDistribution
from .rare import rare_robot_rate
from .rate import RejectRate, clopper_pearson, reject_rate

__all__ = ["ROBOTS", "RobotRate", "robot_rate"]

#: Robots sampled by default: ±6 % (95 %) at 1,000 ppm, ~2 s for 200 poses × 24 tolerances.
ROBOTS = 1_000_000


@dataclass(frozen=True)
class RobotRate:
    """The share of robots whose error exceeds C at one task pose or more (linear model).

    Attributes
    ----------
    estimate : float
        Monte Carlo estimate: rejected robots / robots.
    interval : tuple of float
        Its exact 95 % (Clopper–Pearson) interval.
    rejects, robots : int
        Counts of the Monte Carlo (seed ``seed``).
    lower, upper : float
        Certified bounds from the per-pose rates: the worst pose's lower bound, and the
        union bound ``min(1, Σ_k r_k)``.
    poses : int
        Task poses every robot is judged at.
    seed : int
        The Monte Carlo's seed.
    distribution : ErrorDistribution
        How the errors were drawn.
    model : str
        The Monte Carlo's model: ``linear`` or ``nonlinear`` (the full model).
    method : str
        ``monte carlo`` (``rejects`` of ``robots``), or ``importance sampling`` (``robots``
        drawn from the mixture of the poses' failures, :mod:`.rare`; ``rejects`` is None).
    pose_rejects : ndarray of int or None
        The Monte Carlo's robots above C at each pose (each pose's own simulated rate; None
        for importance sampling).
    """

    estimate: float
    interval: tuple[float, float]
    rejects: int | None
    robots: int
    lower: float
    upper: float
    poses: int
    seed: int
    distribution: ErrorDistribution
    model: str = "linear"
    method: str = "monte carlo"
    pose_rejects: NDArray[np.int64] | None = field(default=None, repr=False)

    def pose_upper(self, level: float = 0.95) -> float | None:
        """The largest per-pose rate's exact upper bound (Clopper–Pearson, at ``level``):
        what the Monte Carlo says of the worst pose alone (None without per-pose counts)."""
        if self.pose_rejects is None or not len(self.pose_rejects):
            return None
        return clopper_pearson(int(np.max(self.pose_rejects)), self.robots, level)[1]

    @property
    def how(self) -> str:
        """``1,000,000 robots`` or ``200,000 robots by importance sampling``."""
        tail = " by importance sampling" if self.method == "importance sampling" else ""
        return f"{self.robots:,} robots{tail}"

    def text(self) -> str:
        """``10,818 ppm of robots [10,617, 11,023]`` (95 %, the Monte Carlo's interval); in
        % from 10 % up."""
        if self.interval[1] >= 0.1:
            lo, hi = (100 * v for v in self.interval)
            return f"{100 * self.estimate:.2f} % of robots [{lo:.2f}, {hi:.2f}]"
        lo, hi = (v * 1e6 for v in self.interval)
        return f"{self.estimate * 1e6:,.0f} ppm of robots [{lo:,.0f}, {hi:,.0f}]"

    def to_dict(self) -> dict[str, object]:
        """Plain-JSON form (fractions, not ppm)."""
        return {"per": "robot", "estimate": self.estimate, "interval": list(self.interval),
                "rejects": self.rejects, "robots": self.robots, "certified_lower": self.lower,
                "certified_upper": self.upper, "poses": self.poses, "seed": self.seed,
                "model": self.model, "method": self.method,
                "worst_pose_simulated_upper": self.pose_upper(),
                "distribution": self.distribution.to_dict()}  # fmt: skip

    def __repr__(self) -> str:
        return (f"RobotRate({self.text()} of {self.how} at {self.poses} poses; "
                f"certified {self.lower * 1e6:.4g}–{self.upper * 1e6:.4g} ppm)")  # fmt: skip


def robot_rate(
    problem: ToleranceProblem,
    tolerances: ArrayLike,
    distribution: ErrorDistribution | str = "normal",
    *,
    robots: int = ROBOTS,
    seed: int = 0,
    rate: RejectRate | None = None,
    model: str = "linear",
    method: str = "auto",
) -> RobotRate:
    """The share of robots built to ``tolerances`` that exceed the requirement at one task
    pose or more: a linear-model Monte Carlo with its exact interval, and certified bounds.

    Parameters
    ----------
    problem : ToleranceProblem
        The task poses and the requirement.
    tolerances : array_like
        The table ``Δ`` (SI).
    distribution : ErrorDistribution or str
        The errors' distribution (a kind name means ``k = 3``).
    robots : int
        Robots sampled (each judged at every pose).
    seed : int
        Seed of the sample.
    rate : RejectRate, optional
        The table's per-pose rates, when already computed.
    model : {"linear", "nonlinear"}
        The Monte Carlo's model: the linearised one, or the problem's full model (each
        robot built and evaluated at every pose; the certified bounds stay linear).
    method : {"auto", "monte carlo", "importance sampling"}
        ``auto``: for normal errors and the linear model, importance sampling of the union of
        the poses (:mod:`.rare`, :data:`~.rare.SAMPLES` robots) when its interval is narrower
        than a Monte Carlo's of ``robots`` would be at its estimate (rare failures, below
        ~1 %), else the Monte Carlo.

    Examples
    --------
    >>> import numpy as np
    >>> from mechtol import ToleranceProblem
    >>> two = ToleranceProblem.of(np.array([[[1.0, 0.0]], [[0.0, 1.0]]]), 3e-3)
    >>> r = robot_rate(two, [3e-3, 3e-3], robots=400_000)   # 1 − (1 − 2Φ(−3))² = 5,393 ppm
    >>> bool(r.interval[0] < 5393e-6 < r.interval[1]), round(r.upper * 1e6)   # union: 2 × 2,700
    (True, 5400)
    """
    from ..validation import monte_carlo

    if isinstance(robots, bool) or int(robots) != robots or robots < 1:
        raise InputError(f"robots must be a positive integer, got {robots!r}")
    dist = distribution if isinstance(distribution, ErrorDistribution) else (
        ErrorDistribution(distribution))  # fmt: skip
    if method not in ("auto", "monte carlo", "importance sampling"):
        raise InputError(f"method {method!r}; use 'auto', 'monte carlo' or "
                         "'importance sampling'")  # fmt: skip
    rate = rate if rate is not None else reject_rate(problem, tolerances, dist)
    lower = float(rate.lower.max())
    upper = float(min(1.0, rate.rates.sum()))
    rare = None
    if method != "monte carlo" and model == "linear":
        rare = rare_robot_rate(problem, tolerances, dist, seed=seed)
        if rare is None and method == "importance sampling":
            raise InputError("importance sampling needs normal errors (the exact conditional "
                             f"draws); the errors are {dist.describe()}")  # fmt: skip
    if rare is not None and (method == "importance sampling" or _narrower(rare, robots)):
        return RobotRate(rare.estimate, rare.interval, None, rare.samples, lower, upper,
                         len(rate.poses), int(seed), dist, "linear",
                         "importance sampling")  # fmt: skip
    mc = monte_carlo(problem, tolerances, samples=int(robots), distribution=dist,
                     model=model, rng=seed)  # fmt: skip
    rejects = round(mc.reject_rate * mc.samples)
    return RobotRate(rejects / mc.samples, clopper_pearson(rejects, mc.samples), rejects,
                     mc.samples, lower, upper, len(rate.poses), int(seed), dist, mc.model,
                     pose_rejects=mc.pose_rejects)  # fmt: skip


def _narrower(rare, robots: int) -> bool:
    """The importance sampling's interval is narrower than a Monte Carlo's of ``robots``
    would be at its estimate (about ``4 √(p / n)`` wide)."""
    lo, hi = rare.interval
    return hi - lo < 4.0 * np.sqrt(max(rare.estimate, 1e-300) / robots)


def worst_pose_text(rate: RejectRate) -> str:
    """``≤ 822 ppm at the worst pose (P157)``: the per-pose figure, said as such."""
    return f"≤ {rate.worst_rate * 1e6:,.4g} ppm at the worst pose ({rate.worst_pose})"


__all__ += ["worst_pose_text"]


@dataclass(frozen=True)
class RobotTable:
    """The largest table whose share of failing robots meets a target (:func:`robot_tolerances`).

    Attributes
    ----------
    table : StatisticalTable
        The table: the per-pose synthesis at the per-pose target found (``table.target``).
    robots : RobotRate
        Its share of robots that fail at one pose or more.
    target : float
        The target per robot.
    evaluations : int
        Per-pose syntheses (each with its Monte Carlo of robots) of the search.
    bound : float or None
        A bound on the objective ``Σ w ln Δ`` of every table whose share of failing robots
        meets the target: the outer relaxation of the per-pose synthesis at the target itself
        (a robot that fails at one pose fails, so every pose's rate is within the target);
        None for a cost objective.
    """

    table: object
    robots: RobotRate
    target: float
    evaluations: int
    bound: float | None = None
    weights: NDArray[np.float64] | None = field(default=None, repr=False)
    per: str = "robot"

    def gap(self, tolerances: ArrayLike) -> float | None:
        """``(bound − Σ w ln Δ) / Σ w`` of a table (the printed one): no table meeting the
        target has a weighted geometric-mean tolerance above ``exp(gap)`` × its own."""
        if self.bound is None or self.weights is None:
            return None
        w = self.weights
        return max(self.bound - float(w @ np.log(np.asarray(tolerances, float))), 0.0) / w.sum()

    @property
    def met(self) -> bool:
        """The Monte Carlo's 95 % upper bound is within the target (of the share of robots,
        or of the worst pose's rate with ``per="pose"``)."""
        if self.per == "pose":
            return float(self.robots.pose_upper()) <= self.target
        return self.robots.interval[1] <= self.target


def robot_tolerances(
    problem: ToleranceProblem,
    target: float,
    distribution: ErrorDistribution | str = "normal",
    *,
    robots: int = ROBOTS,
    seed: int = 0,
    evaluations: int = 8,
    per: str = "robot",
) -> RobotTable:
    """The largest table (the problem's constraints and objective) whose share of robots
    failing at one pose or more stays within ``target``, the Monte Carlo's 95 % upper bound.

    The per-pose synthesis (:func:`~.synthesis.statistical_tolerances`) at a per-pose
    target ``τ`` gives the table of largest volume whose every pose meets ``τ``; the share of
    robots grows with ``τ``, from at most ``K τ`` (``K`` poses, the union bound) to at least
    ``τ`` (the worst pose, for normal errors). The search is in ``log τ``, from ``τ = target``
    (above it for bounded errors, whose per-pose rates are upper bounds only), by regula falsi
    between the largest feasible and the smallest infeasible ``τ``, the same robots every time
    (seed ``seed``), until the share is within 3 % below the target; the per-pose synthesis's
    local step (``refine``) only on the table found, kept when the share still meets it.

    ``per="pose"`` counts each pose apart instead (the worst pose's simulated rate, its exact
    upper bound, within the target): for bounded errors, whose certified per-pose rates are
    upper bounds only, the simulated table is as tight as a normal one's.

    Examples
    --------
    >>> import numpy as np
    >>> from mechtol import ToleranceProblem
    >>> J = np.random.default_rng(0).normal(size=(8, 3, 3))
    >>> t = robot_tolerances(ToleranceProblem.of(J, 1.0), 1e-2, robots=100_000)
    >>> t.met, bool(0.9e-2 < t.robots.interval[1] <= 1e-2), bool(t.table.target < 1e-2)
    (True, True, True)
    """
    from .synthesis import _target, statistical_tolerances

    goal = _target(target)
    dist = distribution if isinstance(distribution, ErrorDistribution) else (
        ErrorDistribution(distribution))  # fmt: skip
    seen: dict[float, tuple] = {}

    if per not in ("robot", "pose"):
        raise InputError(f"per {per!r}; use 'robot' or 'pose'")
    how = "monte carlo" if per == "pose" else "auto"  # per pose: the plain sample's counts

    def upper(r: RobotRate) -> float:
        return r.interval[1] if per == "robot" else float(r.pose_upper())

    def at(log_tau: float, refine: bool = False) -> float:
        t = statistical_tolerances(problem, float(np.exp(log_tau)), dist, refine=refine)
        r = robot_rate(problem, t.tolerances, dist, robots=robots, seed=seed, rate=t.rate,
                       method=how)  # fmt: skip
        seen[log_tau] = (t, r)
        return float(np.log(max(upper(r), 1e-300) / goal))  # ≤ 0: feasible

    top = np.log(goal if dist.kind == "normal" else min(0.5, 1e3 * goal))
    ok, bad = _bracket(at, np.log(goal), top, np.log(goal / len(problem.poses)))
    while ok is not None and bad is not None and len(seen) < evaluations:
        (a, fa), (b, fb) = ok, bad
        if fa > np.log(0.97):
            break  # within 3 % below the target
        x = a + (b - a) * fa / (fa - fb) if fb > fa else (a + b) / 2
        x = min(max(x, a + 0.05 * (b - a)), b - 0.05 * (b - a))  # a step inside the bracket
        fx = at(x)
        ok, bad = ((x, fx), bad) if fx <= 0 else (ok, (x, fx))
    best = max((k for k, (_, r) in seen.items() if upper(r) <= goal), default=None)
    if best is None:
        best = min(seen)  # no sampled τ met it: the smallest tried, flagged by .met
    t, r = seen[best]
    count = len(seen)
    if upper(r) <= goal:  # the local step the search skipped (3x its time), if it keeps
        kept = seen.pop(best)
        if at(best, refine=True) > 0:
            seen[best] = kept  # the refined table lets more robots fail: the search's one
        t, r = seen[best]
        count += 1
    return RobotTable(t, r, goal, count, *_bound(problem, seen[float(np.log(goal))][0]),
                      per=per)  # fmt: skip


def _bound(problem: ToleranceProblem, at_target) -> tuple[float | None, NDArray | None]:
    """The per-pose synthesis at the target's objective bound (its value plus its gap):
    normal errors only, whose per-pose rates are exact (a bounded error's rate is an upper
    bound, which a table meeting the target per robot need not keep)."""
    if (at_target.optimality_gap is None or problem.constraints.cost is not None
            or at_target.distribution.kind != "normal"):  # fmt: skip
        return None, None
    w = setup(problem).weights
    return at_target.objective_value + at_target.optimality_gap * float(w.sum()), w


def _bracket(at, start: float, top: float, bottom: float):
    """``(feasible, infeasible)`` points ``(log τ, h)`` around the target's ``τ``: from
    ``start`` down towards ``bottom`` (the union bound's ``τ``) or up towards ``top``."""
    f0 = at(start)
    if f0 <= 0:
        ok, bad = (start, f0), None
        x = start
        while bad is None and x < top - 1e-12:
            x = min(top, x - f0 + np.log(2.0))  # the share ~ τ: past the target, twice
            fx = at(x)
            ok, bad = ((x, fx), None) if fx <= 0 else (ok, (x, fx))
            f0 = fx
        return ok, bad
    bad, x, fx = (start, f0), start, f0
    while fx > 0 and x > bottom - 2.0:
        x = max(x - fx - np.log(1.5), bottom - 2.0)  # past the estimate, by a margin
        fx = at(x)
        if fx > 0:
            bad = (x, fx)
    return ((x, fx) if fx <= 0 else None), bad


__all__ += ["RobotTable", "robot_tolerances"]
