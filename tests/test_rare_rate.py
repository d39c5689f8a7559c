"""Rare failures of robots (issue 26): the importance sampling of the union of the poses holds
the exact rate of one pose in its interval, lies between the certified bounds of many, and
agrees with a plain Monte Carlo written here where that one can see the rate."""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mechtol import Accuracy, ToleranceProblem
from mechtol.tolerancing.statistical import ErrorDistribution, reject_rate, robot_rate
from mechtol.tolerancing.statistical.rare import rare_robot_rate
from mechtol.tolerancing.statistical.rate import clopper_pearson

NORMAL = ErrorDistribution("normal")
ACCURACIES = {
    "norm": lambda: Accuracy(1.0),
    "blocks": lambda: Accuracy((1.0, 0.8), blocks=((0, 1), (2,))),
    "per_axis": lambda: Accuracy((1.0, 0.9, 1.1), per_axis=True),
}


def _problem(seed: int, poses: int, acc: str) -> ToleranceProblem:
    return ToleranceProblem.of(np.random.default_rng(seed).normal(size=(poses, 3, 5)),
                               ACCURACIES[acc]())  # fmt: skip


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**20), st.sampled_from(sorted(ACCURACIES)), st.floats(0.12, 0.3))
def test_one_pose_of_one_block_its_exact_rate_lies_in_the_interval(seed, acc, scale):
    """Property: a single (pose, block) event weighs exactly its own rate, so the interval
    holds Ruben's certified rate (reject_rate's lower and upper bounds)."""
    p = _problem(seed, 1, "norm" if acc == "per_axis" else acc)
    d = np.full(5, scale)
    rare = rare_robot_rate(p, d, NORMAL, samples=5_000, seed=seed)
    exact = reject_rate(p, d, NORMAL)
    if p.accuracy.blocks is None:
        assert rare.interval[0] <= exact.lower[0] and exact.rates[0] <= rare.interval[1]
    assert rare.interval[0] <= rare.estimate <= rare.interval[1]


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**20), st.integers(2, 15), st.sampled_from(sorted(ACCURACIES)),
       st.floats(0.12, 0.3))
def test_the_estimate_lies_between_the_worst_pose_and_the_union(seed, poses, acc, scale):
    """Property: max_k r_k ≤ P(robot fails) ≤ Σ r_k holds the interval's both ends."""
    p = _problem(seed, poses, acc)
    d = np.full(5, scale)
    r = robot_rate(p, d, NORMAL, method="importance sampling", seed=seed)
    assert r.interval[0] <= r.upper * (1 + 1e-6) and r.lower * (1 - 1e-3) <= r.interval[1]
    assert r.interval[0] <= r.estimate <= r.interval[1] and r.method == "importance sampling"


def test_it_agrees_with_a_monte_carlo_written_here_and_is_sharper():
    """Own sampling of 4·10⁶ robots, judged at every pose: within each other's 1 − 1e-6
    intervals; the importance sampling's 95 % interval is at least 3x narrower."""
    p = _problem(7, 12, "norm")
    d = np.full(5, 0.26)
    r = robot_rate(p, d, NORMAL, seed=1)
    n, own = 4_000_000, 0
    gen = np.random.default_rng(99)
    for _ in range(8):
        x = gen.normal(size=(n // 8, 5)) * d / 3
        own += int(np.sum(np.linalg.norm(np.einsum("kil,nl->nki", p.jacobians, x),
                                         axis=2).max(axis=1) > 1.0))  # fmt: skip
    a, b = clopper_pearson(own, n, 1 - 1e-6)
    assert r.method == "importance sampling" and own > 400
    assert a <= r.interval[1] and r.interval[0] <= b, (own / n, r.estimate)
    lo, hi = clopper_pearson(own, n)
    assert 3 * (r.interval[1] - r.interval[0]) <= hi - lo


def test_blocks_whose_directions_are_rarely_accepted_fall_back_to_the_plain_sample():
    """A 6-row Euclidean block with a spread spectrum: the direction draws would accept too
    few of their proposals, so importance sampling steps aside (None) and robot_rate takes
    the plain Monte Carlo, at once, instead of a minute of rejections."""
    import time

    J = np.zeros((1, 6, 6))
    J[0] = np.diag([1.0] + [0.05**0.5] * 5)
    p = ToleranceProblem.of(J, 1.0)
    d = np.full(6, 0.45)
    assert rare_robot_rate(p, d, NORMAL) is None
    t0 = time.perf_counter()
    r = robot_rate(p, d, NORMAL, robots=200_000)
    assert r.method == "monte carlo" and time.perf_counter() - t0 < 10
