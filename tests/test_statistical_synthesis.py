"""Statistical synthesis to a reject-rate target, and RSS (issue 12, point 3).

Expected values are closed forms or properties, never outputs of the code under test.
"""

import json

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import chi2, norm

from mechtol.tolerancing.problem import ToleranceProblem
from mechtol.tolerancing.statistical import reject_rate, statistical_tolerances


def test_single_output_has_the_closed_form_optimum():
    """Closed form: one pose, one output, normal, k = 3: max Σ ln Δ s.t. Σ m_j² Δ_j²/9 ≤ 1/q₁
    (q₁ the χ²₁ quantile at 1 - target) gives m_j² Δ_j² = 9/(l q₁); inner = outer, so the
    table is optimal."""
    m = np.array([1.0, 2.0, 0.5, 3.0])
    target = 1e-3
    t = statistical_tolerances(m[None, None, :], target, bound=1.0, digits=8)
    ref = np.sqrt(9 / (4 * chi2.isf(target, 1))) / np.abs(m)
    np.testing.assert_allclose(t.tolerances, ref, rtol=1e-6)
    assert t.status == "optimal" and t.met


def _random_problem(seed, r, k=6, l=5):
    rng = np.random.default_rng(seed)
    return ToleranceProblem.of(rng.normal(size=(k, r, l)), 1.0)


@settings(max_examples=4, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), r=st.sampled_from([2, 3]),
       target=st.sampled_from([1e-6, 3.4e-6, 2.7e-3]),
       kind=st.sampled_from(["normal", "uniform", "truncnormal"]))  # fmt: skip
def test_synthesised_table_meets_its_target_and_one_percent_more_does_not(seed, r, target, kind):
    """Property: the certified rate meets the target at every pose; the table 1 % larger in
    every tolerance breaks it somewhere (for normal errors by the certified lower bound)."""
    p = _random_problem(seed, r)
    t = statistical_tolerances(p, target, kind, digits=8, refine=False)
    assert t.met and np.all(t.rate.rates <= target)
    again = reject_rate(p, t.tolerances, kind)
    assert again.worst_rate <= target
    bigger = reject_rate(p, t.tolerances * 1.01, kind)
    worst = bigger.lower.max() if kind == "normal" else bigger.worst_rate
    assert worst > target
    # bounded errors whose worst-case box already passes have no relaxation bound
    assert (t.optimality_gap is None and t.rate.worst_rate == 0) or t.optimality_gap >= 0


def test_issued_table_is_rounded_down_and_certified():
    """Property: 3 significant digits, every one at or below the unrounded optimum's scale,
    and the certified rate within the target."""
    p = _random_problem(7, 3, k=6, l=5)
    t = statistical_tolerances(p, 1e-4, refine=False)
    digits = np.array([float(f"{v:.3g}") for v in t.tolerances])
    np.testing.assert_allclose(t.tolerances, digits, rtol=1e-12)
    assert t.rate.worst_rate <= 1e-4 and t.status in ("optimal", "optimal (inaccurate)")


def test_bounds_and_fixed_values_hold():
    """Property: minimum, maximum and fixed tolerances are honoured."""
    p = _random_problem(5, 2, k=8, l=4)
    free = statistical_tolerances(p, 1e-3, refine=False)
    lo = {"x1": free.tolerances[0] * 1.1}
    hi = {"x2": free.tolerances[1] * 0.5}
    fix = {"x3": free.tolerances[2] * 0.5}
    t = statistical_tolerances(p, 1e-3, minimum=lo, maximum=hi, fixed=fix, refine=False)
    assert t.tolerances[0] >= lo["x1"] and t.tolerances[1] <= hi["x2"]
    assert t.tolerances[2] == fix["x3"] and t.met


def test_rss_is_the_root_sum_square_stackup():
    """Closed form: one output, normal k = 3, the RSS table has Σ m_j² Δ_j² = 1 and a rate of
    2 Φ(-3) = 2,700 ppm; with one variable it is the worst-case table C / |m|."""
    m = np.array([1.0, 2.0, 0.5])
    t = statistical_tolerances(m[None, None, :], method="rss", bound=1.0, digits=8)
    np.testing.assert_allclose(np.sum(m**2 * t.tolerances**2), 1.0, rtol=1e-6)
    np.testing.assert_allclose(t.rate.rates[0], 2 * norm.sf(3.0), rtol=1e-4)
    one = statistical_tolerances(np.array([[[4.0]]]), method="rss", bound=1.0, digits=8)
    np.testing.assert_allclose(one.tolerances, [0.25], rtol=1e-7)
    assert t.status == "heuristic" and t.target is None


def test_larger_target_never_gives_a_smaller_table():
    """Property: a looser target gives a table at least as large (geometric mean)."""
    p = _random_problem(2, 3, k=5, l=4)
    a = statistical_tolerances(p, 1e-6, refine=False)
    b = statistical_tolerances(p, 1e-3, refine=False)
    assert b.gain_over(a) > 1.0


def test_to_dict_is_plain_json():
    p = _random_problem(1, 2, k=4, l=3)
    t = statistical_tolerances(p, 1e-3, refine=False)
    data = json.loads(json.dumps(t.to_dict()))
    assert data["rate"]["worst_rate"] <= 1e-3 and len(data["tolerances"]) == 3




def test_cost_objective_and_groups():
    """Property: a cost objective and an equal-tolerance group are honoured, and the table
    still meets its target; a cheaper (looser) reciprocal cost never raises the cost."""
    from mechtol.tolerancing.cost import CostModel

    p = _random_problem(3, 2, k=5, l=4)
    cost = CostModel("reciprocal", a=0.0, b=1.0)
    t = statistical_tolerances(p, 1e-3, cost=cost, groups=[["x1", "x2"]])
    assert t.met and t.tolerances[0] == t.tolerances[1]
    assert t.objective == "reciprocal cost" and t.optimality_gap is None
    vol = statistical_tolerances(p, 1e-3, groups=[["x1", "x2"]], refine=False)
    assert cost.cost(t.tolerances) <= cost.cost(vol.tolerances) * (1 + 1e-3)
