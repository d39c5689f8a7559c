"""Statistical tolerancing of a study: the table for a reject-rate target, and the rate of a
given table (the glue between a built :class:`~mechtol.study.study.Study` and
:mod:`mechtol.tolerancing.statistical`; the study file, the CLI and the report call these).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..design.sensitivity import sensitivity
from ..errors import InputError
from ..model import Poses
from ..tolerancing.box import ToleranceBox
from ..tolerancing.problem import ToleranceProblem
from ..tolerancing.rounding import IssuedTable
from ..tolerancing.statistical import (
    ErrorDistribution,
    RejectRate,
    StatisticalTable,
    clopper_pearson,
    reject_rate,
    statistical_tolerances,
)
from ..tolerancing.statistical.grow import Grown
from ..tolerancing.statistical.robots import (
    ROBOTS,
    RobotRate,
    RobotTable,
    robot_rate,
    robot_tolerances,
)
from ..tolerancing.synthesis import synthesize_tolerances
from ..tolerancing.validation import monte_carlo
from .sections import StatisticalSettings, parse_reject_rate
from .study import Study

__all__ = ["PoseMonteCarlo", "StatisticalSettings", "StatisticalSynthesis",
           "StatisticalValidation", "parse_reject_rate", "pose_monte_carlo",
           "region_robot_rate", "statistical_synthesis", "statistical_validation",
           "task_text"]  # fmt: skip

Progress = Callable[[str], None]


def _noop(step: str) -> None:
    return None


@dataclass(frozen=True)
class PoseMonteCarlo:
    """Full-model Monte Carlo of a table at chosen poses, one pose at a time.

    Attributes
    ----------
    poses : tuple of str
        The poses sampled.
    rejects : tuple of int
        Rejected samples per pose.
    samples : int
        Samples per pose.
    intervals : tuple of (float, float)
        95 % Clopper–Pearson interval of each pose's rate.
    model : str
        ``nonlinear`` (the full model) or ``linear``.
    """

    poses: tuple[str, ...]
    rejects: tuple[int, ...]
    samples: int
    intervals: tuple[tuple[float, float], ...]
    model: str = "nonlinear"

    @property
    def rates(self) -> NDArray[np.float64]:
        """The observed rate at each pose."""
        return np.array(self.rejects, dtype=float) / self.samples

    def to_dict(self) -> dict[str, object]:
        """Plain-JSON form."""
        return {
            "model": self.model,
            "samples": self.samples,
            "rate_per_pose": dict(zip(self.poses, self.rates.tolist())),
            "interval_per_pose": {p: list(i) for p, i in zip(self.poses, self.intervals)},
        }


def pose_monte_carlo(
    problem: ToleranceProblem,
    tolerances: ArrayLike,
    distribution: ErrorDistribution,
    poses: Sequence[int],
    *,
    samples: int = 100_000,
    model: str = "nonlinear",
    rng: np.random.Generator | int | None = None,
) -> PoseMonteCarlo:
    """The rate of ``tolerances`` at each of ``poses`` (indices) by Monte Carlo of the full
    model (``model="nonlinear"``) or the linearised one, with exact intervals.

    Per-variable ``k`` is sampled exactly (:func:`~mechtol.monte_carlo` takes the
    distribution).
    """
    d = problem.check_tolerances(tolerances)
    mech = problem.require_mechanism("the full-model Monte Carlo") if model == "nonlinear" else None
    gen = np.random.default_rng(rng)
    labels, rejects, intervals = [], [], []
    for i in poses:
        sub = _one_pose(problem, int(i), mech)
        mc = monte_carlo(sub, d, samples=samples, distribution=distribution, model=model,
                         rng=gen)  # fmt: skip
        n_bad = round(mc.reject_rate * mc.samples)
        labels.append(problem.poses.labels[int(i)])
        rejects.append(n_bad)
        intervals.append(clopper_pearson(n_bad, mc.samples))
    return PoseMonteCarlo(tuple(labels), tuple(rejects), int(samples), tuple(intervals), model)


def _one_pose(problem: ToleranceProblem, i: int, mech) -> ToleranceProblem:
    """The problem restricted to pose ``i`` (its full model at that pose only)."""
    label = problem.poses.labels[i]
    if mech is None:
        J = problem.jacobians[i : i + 1]
        return ToleranceProblem(J, problem.names, problem.units, problem.nominal,
                                problem.variations, problem.outputs,
                                Poses(problem.poses.values[i : i + 1], (label,)),
                                problem.accuracy)  # fmt: skip
    sub = mech.with_poses(Poses(problem.poses.values[i : i + 1], (label,)))
    return ToleranceProblem.of(sensitivity(sub), problem.accuracy, mechanism=sub)


@dataclass(frozen=True, repr=False)
class StatisticalSynthesis:
    """The statistical table of a study beside its worst-case (exact) table.

    ``table`` is the certified statistical table; ``worst_case`` the exact method's box under
    the same bounds (``synthesize``: the issued worst-case table it is compared with; None
    when not asked); ``gain`` the geometric mean of the tolerance ratio
    statistical / worst case, ``gains`` per tolerance; ``monte_carlo`` a full-model Monte Carlo
    at the worst poses of the table (when asked); ``robots`` the share of robots that fail at
    one pose or more (:func:`~mechtol.tolerancing.statistical.robot_rate`; the study's
    ``synthesize`` gives it for the printed table, and ``robots_full`` by the full model);
    ``found`` the per-robot search (its objective bound), ``grown`` the rounding's steps up
    within the per-robot target (:func:`~mechtol.tolerancing.statistical.grow.grow_rounded`).
    """

    study: Study
    problem: ToleranceProblem
    settings: StatisticalSettings
    table: StatisticalTable
    worst_case: ToleranceBox | IssuedTable | None = None
    monte_carlo: PoseMonteCarlo | None = None
    gains: NDArray[np.float64] | None = field(default=None)
    robots: RobotRate | None = None
    robots_full: RobotRate | None = None
    grown: Grown | None = None
    found: RobotTable | None = None
    robots_region: RobotRate | None = None

    @property
    def gain(self) -> float | None:
        """Geometric mean of the per-tolerance gains over the worst-case table."""
        return None if self.gains is None else float(np.exp(np.mean(np.log(self.gains))))

    def __repr__(self) -> str:
        g = "" if self.gain is None else f"; {self.gain:.3g}× the worst-case table"
        return f"StatisticalSynthesis({self.table!r}{g})"

    def to_dict(self) -> dict[str, object]:
        st, t = self.study, self.table
        return {
            "study": st.name,
            "settings": self.settings.to_dict(),
            "method": t.method,
            "status": t.status,
            "target": t.target,
            "optimality_gap": t.optimality_gap,
            "tolerances": {
                n: {"value": float(st.display(n, v)), "unit": st.unit_of(n), "si": float(v),
                    "worst_case_si": None if self.worst_case is None
                    else float(self.worst_case.tolerances[i]),
                    "gain": None if self.gains is None else float(self.gains[i])}
                for i, (n, v) in enumerate(zip(st.variables, t.tolerances))
            },
            "gain_geometric_mean": self.gain,
            "rate": {"per": "pose", **t.rate.to_dict()},
            "robots": None if self.robots is None else self.robots.to_dict(),
            "task": task_text(self.study, len(self.problem.poses)),
            "robots_region": None if self.robots_region is None
            else self.robots_region.to_dict(),
            "robots_full_model": None if self.robots_full is None
            else self.robots_full.to_dict(),
            "monte_carlo": None if self.monte_carlo is None else self.monte_carlo.to_dict(),
            "rounding": None if self.grown is None else {
                "stepped_up": list(self.grown.steps), "rejects_rounded_down": self.grown.before,
                "rejects_printed": self.grown.rejects, "robots": self.grown.robots},
            "solve_time": t.solve_time,
        }


def _problem(study: Study, progress: Progress) -> ToleranceProblem:
    progress("sensitivity")
    return study.problem


def statistical_synthesis(
    study: Study,
    settings: StatisticalSettings,
    *,
    worst_case: bool = True,
    samples: int = 0,
    check_poses: int = 3,
    seed: int = 0,
    progress: Progress = _noop,
    problem: ToleranceProblem | None = None,
) -> StatisticalSynthesis:
    """The study's statistical table (its bounds, fixed values, groups, cost), certified.

    Parameters
    ----------
    study : Study
        A built study (:func:`~mechtol.study.load_study`).
    settings : StatisticalSettings
        Target, distribution, ``k``, method.
    worst_case : bool
        Also synthesise the exact worst-case table, for the gains.
    samples : int
        With ``samples > 0``, a full-model Monte Carlo of that many samples at each of the
        ``check_poses`` worst poses of the table (seed ``seed``).
    progress : callable
        ``progress(step)`` before each stage.
    problem : ToleranceProblem, optional
        The study's problem, when the caller built it (computed once); else built here.
    """
    if settings.method == "target" and settings.reject_rate is None:
        raise InputError("synthesis.statistical.reject_rate is needed (e.g. '1000 ppm')")
    problem = problem or _problem(study, progress)  # the study's problem, with its constraints
    dist = settings.distribution_for(study.variables)
    from .messages import study_terms

    progress(f"statistical synthesis ({settings.method}, {dist.describe()})")
    robots = found = None
    with study_terms(study):
        simulated = settings.per == "robot" or dist.kind != "normal"  # bounded: per pose too
        if settings.method == "target" and simulated:
            what = "the share of robots" if settings.per == "robot" else "each pose, simulated"
            progress(f"per-pose target for {what} ({ROBOTS:,} robots a step)")
            found = robot_tolerances(problem, settings.reject_rate, dist, seed=seed,
                                     per=settings.per)  # fmt: skip
            table, robots = found.table, found.robots
        else:
            table = statistical_tolerances(problem, settings.reject_rate, dist,
                                           method=settings.method)  # fmt: skip
    box = gains = None
    if worst_case:
        progress("worst-case synthesis (exact)")
        with study_terms(study):
            box = synthesize_tolerances(problem)
        gains = np.asarray(table.tolerances) / np.asarray(box.tolerances)
    mc = None
    if samples:
        progress(f"Monte Carlo, full model ({samples} samples at {check_poses} poses)")
        worst = np.argsort(-table.rate.rates)[:check_poses]
        mc = pose_monte_carlo(problem, table.tolerances, dist, worst, samples=samples, rng=seed)
    return StatisticalSynthesis(study, problem, settings, table, box, mc, gains, robots,
                                found=found)  # fmt: skip


@dataclass(frozen=True, repr=False)
class StatisticalValidation:
    """The reject rate of a given table: per pose with its certified interval and Cpk-like
    figure, and (when asked) a full-model Monte Carlo at the worst poses."""

    study: Study
    problem: ToleranceProblem
    settings: StatisticalSettings
    rate: RejectRate
    monte_carlo: PoseMonteCarlo | None = None
    robots: RobotRate | None = None
    robots_region: RobotRate | None = None

    @property
    def passed(self) -> bool | None:
        """The study's criterion (None without a target): the share of robots that fail at
        one pose or more within the target (``per = "robot"``: the Monte Carlo's estimate),
        or the rate within it at every pose (``per = "pose"``: certified for normal errors;
        for bounded ones, whose certified rate is an upper bound only, the simulated worst
        pose's exact upper bound)."""
        t = self.settings.reject_rate
        if t is None:
            return None
        if self.settings.per == "robot" and self.robots is not None:
            return bool(self.robots.estimate <= t)
        simulated = None if self.robots is None else self.robots.pose_upper()
        if self.rate.distribution.kind != "normal" and simulated is not None:
            return bool(simulated <= t)  # a bounded error's certified rate is a loose bound
        return bool(self.rate.worst_rate <= t)

    def __repr__(self) -> str:
        return f"StatisticalValidation({self.rate!r})"

    def to_dict(self) -> dict[str, object]:
        r = self.rate
        return {
            "study": self.study.name,
            "settings": self.settings.to_dict(),
            "passed": self.passed,
            "rate": {"per": "pose", **r.to_dict()},
            "robots": None if self.robots is None else self.robots.to_dict(),
            "task": task_text(self.study, len(self.problem.poses)),
            "robots_region": None if self.robots_region is None
            else self.robots_region.to_dict(),
            "worst_cpk": float(r.cpk.min()),
            "monte_carlo": None if self.monte_carlo is None else self.monte_carlo.to_dict(),
        }


def statistical_validation(
    study: Study,
    tolerances: ArrayLike,
    settings: StatisticalSettings,
    *,
    samples: int = 0,
    check_poses: int = 3,
    seed: int = 0,
    progress: Progress = _noop,
    problem: ToleranceProblem | None = None,
) -> StatisticalValidation:
    """The reject rate of ``tolerances`` (SI, the study's variable order) at every pose.

    ``rate.rates`` bounds the linearised rate from above (``rate.lower`` from below for normal
    errors); ``rate.cpk`` is the Cp of a centred two-sided normal characteristic with the same
    rate.  With ``samples``, a full-model Monte Carlo at the ``check_poses`` worst poses with
    Clopper–Pearson intervals.
    """
    if isinstance(samples, bool) or int(samples) != samples or samples < 0:
        raise InputError(f"samples must be an integer >= 0, got {samples!r}")
    problem = problem or _problem(study, progress)
    dist = settings.distribution_for(study.variables)
    progress(f"reject rate per pose ({dist.describe()})")
    rate = reject_rate(problem, tolerances, dist)
    mc = None
    if samples:
        progress(f"Monte Carlo, full model ({samples} samples at {check_poses} poses)")
        worst = np.argsort(-rate.rates)[:check_poses]
        mc = pose_monte_carlo(problem, tolerances, dist, worst, samples=int(samples), rng=seed)
    progress(f"share of robots that fail at one pose or more ({ROBOTS:,} robots, linear)")
    robots = robot_rate(problem, tolerances, dist, seed=seed, rate=rate)
    dense = region_robot_rate(study, tolerances, dist, seed=seed)
    return StatisticalValidation(study, problem, settings, rate, mc, robots, dense)


def task_text(study, poses: int) -> str:
    """What a share of robots covers: ``the 200 poses``, or for a region of postures
    ``the 200 sampled postures of the region (not the region between them)``."""
    sample = getattr(study.spec.poses, "sample", None) if study is not None else None
    region = study is not None and (study.region is not None
                                    or getattr(sample, "ranges", None) is not None)  # fmt: skip
    if not region:
        return f"the {poses} poses"
    return f"the {poses} sampled postures of the region (not the region between them)"


REGION_POSTURES = 1_000  # postures drawn from a study's region for its share of robots
REGION_ROBOTS = 200_000  # robots judged there: ±14 % at 1,000 ppm, a few seconds


def region_robot_rate(study: Study, tolerances: ArrayLike, distribution: ErrorDistribution,
                      postures: int = REGION_POSTURES, seed: int = 0) -> RobotRate | None:
    """The share of robots failing at one of the study's postures and ``postures`` more drawn
    uniformly from its region (linear model): nearer the region's own share than its sampled
    postures' (a lower estimate still: the region is a continuum); None without a region, or
    for a calibrated study (each robot's calibration is identified at its measurement
    postures, simulated per robot only by the full model).

    The postures are drawn apart from the study's (seed ``seed``), and the same robots are
    judged at all of them (:func:`~mechtol.tolerancing.statistical.robot_rate`,
    :data:`REGION_ROBOTS` robots of the study's seed: with a plain Monte Carlo, the first
    robots of the study's own share).
    """
    if study.region is None or study.calibration is not None:
        return None
    R = study.region
    gen = np.random.default_rng(seed + 1)  # not the study's own draw of its postures
    own = study.mechanism.poses
    Q = np.vstack([own.values, R[:, 0] + gen.random((int(postures), len(R))) * (R[:, 1] - R[:, 0])])
    labels = (*own.labels, *(f"R{i + 1}" for i in range(int(postures))))
    mech = study.mechanism.with_poses(Poses(Q, labels))
    dense = ToleranceProblem.of(sensitivity(mech), study.requirement, mechanism=mech)
    return robot_rate(dense, study.problem.check_tolerances(tolerances), distribution,
                      robots=REGION_ROBOTS)
