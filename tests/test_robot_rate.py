"""The share of robots that fail at one pose or more (issue 26): certified between the worst
pose and the union of the poses, estimated by a Monte Carlo that agrees with one written
here, for normal and uniform errors."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mechtol import ToleranceProblem
from mechtol.tolerancing.statistical import ErrorDistribution, clopper_pearson, robot_rate


def _problem(seed: int, poses: int, l: int = 5) -> ToleranceProblem:
    J = np.random.default_rng(seed).normal(size=(poses, 3, l))
    return ToleranceProblem.of(J, 1.0)


def test_one_pose_the_certified_bounds_are_the_pose_rate_and_hold_the_estimate():
    """One pose: the worst pose and the union of the poses are the same rate."""
    p = _problem(1, 1)
    d = np.full(5, 0.45)
    r = robot_rate(p, d, "normal", robots=200_000, seed=3)
    assert r.lower == pytest.approx(r.upper, rel=1e-3)
    assert r.interval[0] <= r.upper and r.lower <= r.interval[1]


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**20), st.integers(2, 12), st.floats(0.2, 0.5))
def test_the_estimate_lies_between_the_worst_pose_and_the_union(seed, poses, scale):
    """Property: max_k r_k ≤ P(robot fails) ≤ Σ r_k, so the estimate's interval (at a level
    that cannot miss by chance here, 1 − 1e-9) meets [lower, upper]."""
    p = _problem(seed, poses)
    r = robot_rate(p, np.full(5, scale), "normal", robots=20_000, seed=seed, method="monte carlo")
    lo, hi = clopper_pearson(r.rejects, r.robots, level=1 - 1e-9)
    assert r.lower <= r.upper
    assert lo <= r.upper * (1 + 1e-9) and r.lower * (1 - 1e-3) <= hi


@pytest.mark.parametrize("kind", ["normal", "uniform"])
def test_the_estimate_agrees_with_a_monte_carlo_written_here(kind):
    """Own sampling: each robot's errors drawn once, judged at every pose (max of the
    norms); both estimates within each other's 1 − 1e-6 intervals."""
    p = _problem(7, 8)
    d = np.full(5, 0.5 if kind == "uniform" else 0.35)
    r = robot_rate(p, d, ErrorDistribution(kind, 3), robots=300_000, seed=1, method="monte carlo")
    gen = np.random.default_rng(99)
    n = 300_000
    x = gen.uniform(-1, 1, (n, 5)) * d if kind == "uniform" else gen.normal(size=(n, 5)) * d / 3
    worst = np.linalg.norm(np.einsum("kil,nl->nki", p.jacobians, x), axis=2).max(axis=1)
    own = int(np.sum(worst > 1.0))
    a, b = clopper_pearson(own, n, 1 - 1e-6)
    c, e = clopper_pearson(r.rejects, r.robots, 1 - 1e-6)
    assert a <= e and c <= b, (own / n, r.estimate)
    assert r.estimate > 1e-3  # a rate the check can see


def test_the_variance_shares_are_each_errors_part_of_the_worst_poses_variance():
    """Own formula: at the pose of the largest rate, Σ_i (J_ij / C)² σ_j² over the total."""
    from mechtol.cli.statistical import variance_shares
    from mechtol.tolerancing.statistical import statistical_tolerances

    J = np.random.default_rng(5).normal(size=(4, 3, 3))
    p = ToleranceProblem.of(J, 2.0)
    t = statistical_tolerances(p, 1e-2, "normal")
    k = int(np.argmax(t.rate.rates))
    own = (J[k] ** 2).sum(axis=0) * (t.tolerances / 3) ** 2
    share = variance_shares(p, t)
    assert share == pytest.approx(100 * own / own.sum(), rel=1e-9)
    assert share.sum() == pytest.approx(100.0)
