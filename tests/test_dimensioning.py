"""Robust dimensioning: multi-start optimiser, optimal sets, secondary criterion, grid."""

import numpy as np
import pytest

from mechtol import InputError, evaluate_grid, robust_dimensions


def test_unique_minimum_is_found_and_reported_unique():
    res = robust_dimensions(
        lambda x: (x[0] - 1) ** 2 + (x[1] + 2) ** 2 + 3, [(-5, 5), (-5, 5)], starts=5, rng=0
    )
    assert res.unique and res.status == "optimal"
    assert np.allclose(res.x, [1, -2], atol=1e-5) and res.index == pytest.approx(3)


def test_minimum_on_a_circle_is_reported_as_a_set_and_secondary_chooses():
    ring = lambda x: (x[0] ** 2 + x[1] ** 2 - 4) ** 2  # noqa: E731 - minimum: circle of radius 2
    res = robust_dimensions(
        ring,
        [(0.1, 3), (0.1, 3)],
        starts=10,
        rng=1,
        set_rtol=1e-10,
        secondary=lambda x: abs(x[1] - x[0]),
        secondary_criterion="|x2-x1|",
    )
    assert not res.unique and res.status == "optimal set"
    assert np.allclose(np.hypot(*res.optimal_set.T), 2.0, atol=1e-4)
    assert np.allclose(res.x, [np.sqrt(2), np.sqrt(2)], atol=1e-4)


def test_constraints_are_respected():
    res = robust_dimensions(
        lambda x: x[0] ** 2, [(-3, 3)], constraints=[lambda x: x[0] - 1.0], starts=4, rng=0
    )
    assert res.x[0] == pytest.approx(1.0, abs=1e-6)


def test_the_seed_draws_the_starts():
    # sin(3x) + 0.1 x² has five local minima on [-4, 4]: from one start, the seed decides which
    # is found (so rng is used, not ignored), and the same seed finds the same one again
    f = lambda x: np.sin(3 * x[0]) + 0.1 * x[0] ** 2  # noqa: E731
    found = [float(robust_dimensions(f, [(-4, 4)], starts=1, rng=s).x[0]) for s in range(6)]
    assert len({round(x, 4) for x in found}) >= 3
    again = [float(robust_dimensions(f, [(-4, 4)], starts=1, rng=s).x[0]) for s in range(6)]
    assert again == found


def test_bad_bounds_and_infeasible_problems_are_explained():
    with pytest.raises(InputError, match=r"bounds\[0\]"):
        robust_dimensions(lambda x: x[0], [(2, 1)])
    with pytest.raises(InputError, match="no feasible design"):
        robust_dimensions(lambda x: x[0], [(0, 1)], constraints=[lambda x: -1.0], starts=2)


def test_grid_and_optimizer_agree():
    f = lambda X: (X[:, 0] - 0.3) ** 2 + (X[:, 1] - 0.7) ** 2  # noqa: E731
    grid = evaluate_grid(f, [np.linspace(0, 1, 101)] * 2, vectorized=True)
    res = robust_dimensions(lambda x: f(x[None])[0], [(0, 1), (0, 1)], starts=3, rng=0)
    assert np.allclose(grid.argmin(), res.x, atol=0.01)


def test_grid_with_no_feasible_design_says_so():
    grid = evaluate_grid(lambda X: np.full(len(X), np.nan), [np.linspace(0, 1, 3)], vectorized=True)
    assert not grid.feasible and np.isnan(grid.minimum) and "nan" in repr(grid)
    with pytest.raises(InputError, match="no feasible design"):
        grid.argmin()
    with pytest.raises(InputError, match="2 names given for 1 grid axes"):
        evaluate_grid(lambda X: X[:, 0], [np.linspace(0, 1, 3)], names=("a", "b"), vectorized=True)
    with pytest.raises(InputError, match="returned 1 values for 3 designs"):
        evaluate_grid(lambda X: [0.0], [np.linspace(0, 1, 3)], vectorized=True)


@pytest.mark.parametrize(
    ("kw", "msg"),
    [
        ({"starts": 2.5}, "whole number"),
        ({"starts": 0}, "whole number"),
        ({"set_rtol": -1.0}, "set_rtol"),
        ({"workers": 0}, "workers"),
        ({"workers": 1.5}, "workers"),
    ],
)
def test_bad_optimiser_options_are_rejected(kw, msg):
    with pytest.raises(InputError, match=msg):
        robust_dimensions(lambda x: x[0] ** 2, [(-1, 1)], **kw)


def test_an_index_must_return_one_number():
    with pytest.raises(InputError, match="must return one number"):
        robust_dimensions(lambda x: np.array([x[0], x[0]]), [(-1, 1)], starts=1)


@pytest.mark.parametrize("method", ["SLSQP", "Nelder-Mead"])
def test_parallel_local_searches_give_the_sequential_result(method):
    # a closure (not picklable) with a shared offset: the forked workers inherit it
    offset = np.array([0.3, -0.2])
    f = lambda x: float(np.sin(3 * x[0]) + 0.1 * np.sum((x - offset) ** 2))  # noqa: E731
    one = robust_dimensions(f, [(-4, 4), (-4, 4)], starts=5, rng=3, method=method)
    two = robust_dimensions(f, [(-4, 4), (-4, 4)], starts=5, rng=3, method=method, workers=2)
    assert np.array_equal(one.x, two.x) and one.minimum == two.minimum
    assert np.array_equal(one.optimal_set, two.optimal_set) and one.converged == two.converged
