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

from dataclasses import dataclass

from numpy.typing import ArrayLike

from ...errors import InputError
from ..problem import ToleranceProblem
from .distributions import ErrorDistribution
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
    """

    estimate: float
    interval: tuple[float, float]
    rejects: int
    robots: int
    lower: float
    upper: float
    poses: int
    seed: int
    distribution: ErrorDistribution

    def text(self) -> str:
        """``10,818 ppm of robots [10,617, 11,023]`` (95 %, the Monte Carlo's interval)."""
        lo, hi = (v * 1e6 for v in self.interval)
        return f"{self.estimate * 1e6:,.0f} ppm of robots [{lo:,.0f}, {hi:,.0f}]"

    def to_dict(self) -> dict[str, object]:
        """Plain-JSON form (fractions, not ppm)."""
        return {"per": "robot", "estimate": self.estimate, "interval": list(self.interval),
                "rejects": self.rejects, "robots": self.robots, "certified_lower": self.lower,
                "certified_upper": self.upper, "poses": self.poses, "seed": self.seed,
                "model": "linear", "distribution": self.distribution.to_dict()}  # fmt: skip

    def __repr__(self) -> str:
        return (f"RobotRate({self.text()} of {self.robots:,} sampled at {self.poses} poses; "
                f"certified {self.lower * 1e6:.4g}–{self.upper * 1e6:.4g} ppm)")  # fmt: skip


def robot_rate(
    problem: ToleranceProblem,
    tolerances: ArrayLike,
    distribution: ErrorDistribution | str = "normal",
    *,
    robots: int = ROBOTS,
    seed: int = 0,
    rate: RejectRate | None = None,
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
    rate = rate if rate is not None else reject_rate(problem, tolerances, dist)
    mc = monte_carlo(problem, tolerances, samples=int(robots), distribution=dist,
                     model="linear", rng=seed)  # fmt: skip
    rejects = round(mc.reject_rate * mc.samples)
    lower = float(rate.lower.max())
    upper = float(min(1.0, rate.rates.sum()))
    return RobotRate(rejects / mc.samples, clopper_pearson(rejects, mc.samples), rejects,
                     mc.samples, lower, upper, len(rate.poses), int(seed), dist)  # fmt: skip


def worst_pose_text(rate: RejectRate) -> str:
    """``≤ 822 ppm at the worst pose (P157)``: the per-pose figure, said as such."""
    return f"≤ {rate.worst_rate * 1e6:,.4g} ppm at the worst pose ({rate.worst_pose})"


__all__ += ["worst_pose_text"]
