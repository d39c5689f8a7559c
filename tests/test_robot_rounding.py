"""The rounding of a per-robot table spends the budget that rounding down left (issue 26):
the kept robots count exactly what the whole Monte Carlo counts, and every step up is checked
again by a recount of the printed table."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mechtol import Accuracy, ToleranceProblem, monte_carlo
from mechtol.tolerancing.statistical import ErrorDistribution, robot_rate
from mechtol.tolerancing.statistical.grow import GrowOptions, grow_rounded, max_rejects
from mechtol.tolerancing.statistical.rate import clopper_pearson
from mechtol.tolerancing.statistical.sample import RobotSample
from mechtol.units import parse_quantity

ACCURACIES = {
    "norm": lambda: Accuracy(1.0),
    "blocks": lambda: Accuracy((1.0, 0.8), blocks=((0, 1), (2,))),
    "per_axis": lambda: Accuracy((1.0, 0.9, 1.1), per_axis=True),
}


def _problem(seed: int, poses: int, accuracy: str, l: int = 4) -> ToleranceProblem:
    J = np.random.default_rng(seed).normal(size=(poses, 3, l))
    return ToleranceProblem.of(J, ACCURACIES[accuracy]())


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**20), st.integers(1, 9), st.sampled_from(sorted(ACCURACIES)),
       st.sampled_from(["normal", "uniform", "truncnormal"]), st.floats(0.0, 1.0))
def test_the_kept_robots_count_what_the_whole_monte_carlo_counts(seed, poses, acc, kind, at):
    """Property: for a table anywhere in the range, the sample's count over the robots it kept
    is the count of monte_carlo over all of them (the same draws)."""
    p = _problem(seed, poses, acc)
    rng = np.random.default_rng(seed + 1)
    start = rng.uniform(0.2, 0.4, 4) * (1.0 if kind == "normal" else 0.4)
    high = start * rng.uniform(1.0, 1.3, 4)
    table = start + at * (high - start)
    s = RobotSample(p, start, high, kind, robots=40_000, seed=seed)
    mc = monte_carlo(p, table, samples=40_000, distribution=kind, rng=seed)
    assert s.failing(table) == round(mc.reject_rate * 40_000)
    assert s.kept <= 40_000


def test_a_trial_and_its_acceptance_move_the_same_errors():
    """Accepting a trial's table gives the counts of that table, and the next trial starts
    there."""
    p = _problem(3, 6, "norm")
    t = np.full(4, 0.3)
    s = RobotSample(p, t, 1.3 * t, "normal", robots=50_000, seed=2)
    cols = np.array([1, 2])
    n, errors = s.trial(cols, np.array([0.36, 0.33]))
    s.accept(cols, np.array([0.36, 0.33]), errors)
    assert s.failing() == n == s.failing(np.array([0.3, 0.36, 0.33, 0.3]))
    with pytest.raises(ValueError):
        s.failing(np.full(4, 0.5))  # outside the screened range


def test_max_rejects_is_the_last_count_within_the_target():
    """The count and the next one on either side of the target (their exact intervals)."""
    for target, n in [(1e-3, 1_000_000), (5e-3, 20_000), (0.2, 500)]:
        m = max_rejects(target, n)
        assert clopper_pearson(m, n)[1] <= target < clopper_pearson(m + 1, n)[1]


@pytest.mark.parametrize("kind", ["normal", "uniform"])
def test_grown_tables_stay_on_their_steps_within_the_target_and_bounds(kind):
    """A rounded-down table stepped up: on the 3-digit ladder (its texts read back give its
    values), never below the input, the group equal, the maximum kept, and a recount of the
    printed table by robot_rate within the target."""
    J = np.random.default_rng(5).normal(size=(12, 3, 4))
    p = ToleranceProblem.of(J, 1e-3).with_constraints(groups=[["x1", "x2"]],
                                                      maximum={"x4": 2.05e-4})
    # each about half its target, with room to grow (an own count: 0.64 %, 0.42 %)
    d = np.array([2.0e-4, 2.0e-4, 2.1e-4, 2.0e-4]) * (1.5 if kind == "normal" else 1.0)
    d[3] = 2.0e-4
    texts = tuple(f"{v * 1e6:g} um" for v in d)
    target = 1e-2
    dist = ErrorDistribution(kind)
    g = grow_rounded(p, d, texts, ("um",) * 4, target, dist, GrowOptions(robots=100_000))
    assert np.allclose([parse_quantity(x, "length") for x in g.texts], g.tolerances, rtol=0,
                       atol=1e-18)  # fmt: skip
    assert np.all(g.tolerances >= d) and g.tolerances[0] == g.tolerances[1]
    assert g.tolerances[3] <= 2.05e-4 * (1 + 1e-12) and g.tolerances[2] > d[2]
    r = robot_rate(p, g.tolerances, dist, robots=100_000, method="monte carlo")
    assert r.rejects == g.rejects and r.interval[1] <= target
    assert g.rejects >= g.before and len(g.steps) > 0


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**20), st.integers(1, 9), st.sampled_from(sorted(ACCURACIES)),
       st.sampled_from(["normal", "uniform"]))
def test_per_pose_the_kept_robots_count_the_worst_poses_rejects(seed, poses, acc, kind):
    """Property: counted per pose, the sample gives the most robots failing at one pose —
    monte_carlo's own per-pose counts, whose maximum it is."""
    p = _problem(seed, poses, acc)
    start = np.full(4, 0.3 if kind == "normal" else 0.12)
    s = RobotSample(p, start, 1.2 * start, kind, robots=30_000, seed=seed)
    s.per = "pose"
    mc = monte_carlo(p, 1.1 * start, samples=30_000, distribution=kind, rng=seed)
    assert s.failing(1.1 * start) == int(mc.pose_rejects.max())


def test_a_per_pose_target_for_uniform_errors_is_met_tightly_by_simulation():
    """Bounded errors per pose: the certified per-pose rate is an upper bound far above the
    true one, so the target is met by the robots' own per-pose counts. An own Monte Carlo
    (uniform errors, each pose apart) puts the worst pose near the target, not far below."""
    from mechtol.tolerancing.statistical.robots import robot_tolerances

    J = np.random.default_rng(4).normal(size=(10, 3, 5))
    p = ToleranceProblem.of(J, 1.0)
    found = robot_tolerances(p, 1e-3, "uniform", robots=200_000, per="pose")
    assert found.met and found.robots.pose_upper() <= 1e-3
    d = found.table.tolerances
    x = np.random.default_rng(77).uniform(-1, 1, (400_000, 5)) * d
    worst_pose = max(np.mean(np.linalg.norm(x @ Jk.T, axis=1) > 1.0) for Jk in J)
    assert 0.5e-3 <= worst_pose <= 1.2e-3, worst_pose
    assert found.table.rate.worst_rate > 3 * worst_pose  # the certified bound is far above
