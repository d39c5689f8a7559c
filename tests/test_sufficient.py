"""The sufficient box (Caro 2005, eqs 14 and 16) solved in closed form by water-filling: equal
to an independent convex model (cvxpy + Clarabel) under bounds, groups and fixed values."""

import cvxpy as cp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mechtol import synthesize_tolerances
from mechtol.errors import InputError


def _reference(c, lo, hi, groups, fixed):
    """``max Σ log z`` s.t. ``c·z ≤ 1``, bounds, groups, fixed: as a convex program."""
    z = cp.Variable(len(c), pos=True)
    cons = [c @ z <= 1, z >= lo]
    cons += [z[j] <= hi[j] for j in range(len(c)) if np.isfinite(hi[j])]
    cons += [z[g[0]] == z[j] for g in groups for j in g[1:]]
    cons += [z[i] == v for i, v in fixed.items()]
    tight = {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12}
    cp.Problem(cp.Maximize(cp.sum(cp.log(z))), cons).solve(solver="CLARABEL", **tight)
    return np.asarray(z.value)


@pytest.mark.filterwarnings("ignore:Solution may be inaccurate")
@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), use_lo=st.booleans(), use_hi=st.booleans(),
       grouped=st.booleans(), fix=st.booleans())  # fmt: skip
def test_water_filling_equals_an_independent_convex_model(seed, use_lo, use_hi, grouped, fix):
    rng = np.random.default_rng(seed)
    l = 5
    J = rng.normal(size=(4, 2, l)) * rng.uniform(0.1, 10, l)
    c = np.linalg.norm(J, axis=1).max(axis=0)
    free = synthesize_tolerances(J, 1.0, method="sufficient").tolerances
    lo = np.where(rng.random(l) < 0.4, free * rng.uniform(1.0, 1.8, l), 0.0) if use_lo else 0.0
    lo = np.broadcast_to(lo, (l,)).astype(float)
    hi = np.where(rng.random(l) < 0.5, free * rng.uniform(0.3, 0.9, l), np.inf) if use_hi \
        else np.full(l, np.inf)  # fmt: skip
    hi = np.maximum(hi, lo * 1.01)
    names = [f"x{j + 1}" for j in range(l)]
    groups = [["x1", "x2"]] if grouped else []
    fixed = {"x4": float(max(lo[3], min(free[3] * 0.5, hi[3])))} if fix else {}
    kw = {"minimum": dict(zip(names, lo)), "maximum": dict(zip(names, hi)),
          "groups": groups, "fixed": fixed}  # fmt: skip
    if grouped:  # a group shares one tolerance: the tighter of its bounds
        lo[[0, 1]], hi[[0, 1]] = lo[[0, 1]].max(), hi[[0, 1]].min()
        if lo[0] > hi[0]:
            return
    if c @ np.maximum(lo, [fixed.get(n, 0.0) for n in names]) > 1:
        return  # the minimum box breaks the condition: refused (tested elsewhere)
    box = synthesize_tolerances(J, 1.0, method="sufficient", **kw)
    ref = _reference(c, np.maximum(lo, 1e-12), hi, [[0, 1]] if grouped else [],
                     {3: fixed["x4"]} if fix else {})  # fmt: skip
    assert c @ box.tolerances <= 1 + 1e-12  # the sufficient condition holds
    # the closed form is exact; the reference solver stops near 1e-8 (it reports its 1e-12
    # request as inaccurate at some seeds, e.g. 1860): no better objective, the same box to
    # the reference's accuracy
    assert np.sum(np.log(box.tolerances)) >= np.sum(np.log(ref)) - 1e-7
    assert np.sum(np.log(box.tolerances)) == pytest.approx(np.sum(np.log(ref)), abs=1e-6)
    np.testing.assert_allclose(box.tolerances, ref, rtol=1e-4)


def test_equal_costs_share_the_budget_equally_and_a_costless_variable_needs_a_maximum():
    """Closed form: with c_j = 1 for 3 variables, Δ_j = 1/3; a fourth variable with no effect
    makes the box unbounded unless it has a maximum, which it then takes."""
    J = np.zeros((1, 1, 4))
    J[0, 0, :3] = 1.0
    with pytest.raises(InputError, match="x4: no effect"):
        synthesize_tolerances(J, 1.0, method="sufficient")
    box = synthesize_tolerances(J, 1.0, method="sufficient", maximum={"x4": 0.5})
    np.testing.assert_allclose(box.tolerances, [1 / 3, 1 / 3, 1 / 3, 0.5], rtol=1e-12)


def test_overlapping_and_repeated_groups_are_one_tolerance():
    """Groups sharing a variable are one group, a name listed twice counts once: the same box
    as the merged group (and as the independent convex model)."""
    J = np.random.default_rng(3).normal(size=(3, 2, 4))
    c = np.linalg.norm(J, axis=1).max(axis=0)
    chain = [["x1", "x2"], ["x2", "x3"]]
    chained = synthesize_tolerances(J, 1.0, method="sufficient", groups=chain)
    merged = synthesize_tolerances(J, 1.0, method="sufficient", groups=[["x1", "x2", "x3"]])
    np.testing.assert_allclose(chained.tolerances, merged.tolerances, rtol=1e-12)
    ref = _reference(c, np.full(4, 1e-12), np.full(4, np.inf), [[0, 1, 2]], {})
    np.testing.assert_allclose(chained.tolerances, ref, rtol=1e-5)
    twice = synthesize_tolerances(J, 1.0, method="sufficient", groups=[["x1", "x1"]])
    alone = synthesize_tolerances(J, 1.0, method="sufficient")
    np.testing.assert_allclose(twice.tolerances, alone.tolerances, rtol=1e-12)
    fixed = synthesize_tolerances(J, 1.0, method="sufficient", groups=chain, fixed={"x3": 0.05})
    np.testing.assert_allclose(fixed.tolerances[:3], 0.05, rtol=1e-12)
