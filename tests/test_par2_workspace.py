"""PAR2 workspace (Brahmia et al. 2022, sec. 2.3) and the ε-constraint method (sec. 3)."""

import numpy as np
import pytest

from mechtol import InputError, epsilon_constraint, pareto_front
from mechtol.models import PAR2_JOINT_RANGES, par2_sw_eq6, par2_workspace

TABLE1 = (0.44, 0.4, 0.6)  # Table 1: D - d, La, Lb (m)


def _raster_area(Dd, La, Lb, h=2e-3):
    """Independent area: Cartesian raster of C, inverse kinematics of each branch (both
    solutions), kept when some solution has q in the sec. 3 ranges and the eq. 7 limits."""
    x, z = np.meshgrid(np.arange(-1.2, 1.2, h), np.arange(-1.6, 0.0, h), indexing="ij")
    C = np.column_stack([x.ravel(), z.ravel()])
    th = np.mod(np.arctan2(C[:, 1], C[:, 0]), 2 * np.pi)
    keep = (th >= 4 * np.pi / 3) & (th <= 5 * np.pi / 3)
    for P, (lo, hi) in zip((np.array([Dd / 2, 0]), np.array([-Dd / 2, 0])), PAR2_JOINT_RANGES):
        d = np.linalg.norm(C - P, axis=1)
        a = (La**2 - Lb**2 + d**2) / (2 * d)
        with np.errstate(invalid="ignore"):
            hh = np.sqrt(La**2 - a**2)
        u = (C - P) / d[:, None]
        n = np.column_stack([-u[:, 1], u[:, 0]])
        ok_branch = np.zeros(len(C), bool)
        for s in (1, -1):
            A = P + a[:, None] * u + s * hh[:, None] * n
            q = np.mod(np.arctan2(A[:, 1] - P[1], A[:, 0] - P[0]), 2 * np.pi)
            q = np.where(q < lo - 1e-12, q + 2 * np.pi, q)
            e1, e2 = P - A, C - A
            cosang = np.sum(e1 * e2, 1) / (np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1))
            elbow = np.arccos(np.clip(cosang, -1, 1))
            ok_branch |= (q >= lo) & (q <= hi) & (elbow >= np.pi / 6) & (elbow <= 11 * np.pi / 12)
        keep &= ok_branch
    return keep.sum() * h * h


def test_numerical_area_equals_an_independent_raster_of_the_inverse_model():
    ws = par2_workspace(*TABLE1, n=200)
    assert ws.area == pytest.approx(_raster_area(*TABLE1), rel=2e-3)
    other = (0.3, 0.5, 0.8)
    assert par2_workspace(*other, n=200).area == pytest.approx(_raster_area(*other), rel=2e-3)


def test_numerical_area_converges_and_the_limits_and_kappa_only_remove_area():
    a = [par2_workspace(*TABLE1, n=n).area for n in (60, 120, 240)]
    assert abs(a[2] - a[1]) < 0.005 * a[2]
    assert par2_workspace(*TABLE1, limits=False).area > a[1]
    k5 = par2_workspace(*TABLE1, kappa_max=5)
    assert k5.area < a[1] and k5.max_kappa <= 5


def test_eq6_without_the_offset_term_has_its_closed_form():
    # ½ Δθ (L_max² - L_min²) with Δθ = π/3 and eq. 8 at the elbow limits π/6, 11π/12
    expected = np.pi / 6 * 2 * 0.4 * 0.6 * (np.cos(np.pi / 6) - np.cos(11 * np.pi / 12))
    assert par2_sw_eq6(*TABLE1, "no-offset") == pytest.approx(expected, rel=1e-12)
    assert par2_sw_eq6(*TABLE1, "extremes") >= par2_sw_eq6(*TABLE1, "q1-max")


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: par2_workspace(-0.1, 0.4, 0.6), "D - d must be a positive"),
        (lambda: par2_workspace(0.44, 0.4, 0.6, n=2), "n must be an integer"),
        (lambda: par2_sw_eq6(0.44, 0.4, 0.6, "median"), "unknown reading 'median'"),
    ],
)
def test_bad_workspace_input_is_named(call, match):
    with pytest.raises(InputError, match=match):
        call()


# ------------------------------------------------------------------ ε-constraint method
def _f(x):
    return x[0] + x[1]


def _g(x):
    return x[0] ** 2 + x[1] ** 2


def test_epsilon_constraint_finds_the_analytic_optimum():
    # max x1 + x2 s.t. x1² + x2² ≤ ε on [0, 1]²: x1 = x2 = √(ε/2), value √(2ε)
    d = epsilon_constraint(_f, _g, [(0, 1), (0, 1)], 0.5, grid=6)
    assert d.objective == pytest.approx(1.0, abs=2e-3) and d.binding
    assert d.x == pytest.approx([0.5, 0.5], abs=0.02)
    free = epsilon_constraint(_f, _g, [(0, 1), (0, 1)], 3.0)  # the constraint is slack
    assert free.objective == pytest.approx(2.0) and len(free.at_bounds) == 2


def test_pareto_front_is_monotone_and_reports_infeasible_epsilons():
    front = pareto_front(_f, _g, [(0.1, 1), (0.1, 1)], [0.01, 0.1, 0.5, 1.0, 2.0])
    assert np.isnan(front.objectives[0])  # below 0.1² + 0.1²: no design
    ok = front.objectives[1:]
    assert np.all(np.diff(ok) >= -1e-9)
    assert ok == pytest.approx(np.sqrt(2 * np.array([0.1, 0.5, 1.0, 2.0])), abs=3e-3)
    with pytest.raises(InputError, match=r"smallest value found is 0\.02"):
        epsilon_constraint(_f, _g, [(0.1, 1), (0.1, 1)], 0.01)
    with pytest.raises(InputError, match="bounds must be finite"):
        pareto_front(_f, _g, [(1, 0)], [1.0])


def test_pareto_front_polishes_in_parallel_give_the_same_front():
    eps = [0.01, 0.1, 0.5, 1.0, 2.0]
    one = pareto_front(_f, _g, [(0.1, 1), (0.1, 1)], eps)
    two = pareto_front(_f, _g, [(0.1, 1), (0.1, 1)], eps, workers=2)
    assert np.array_equal(one.designs, two.designs, equal_nan=True)
    assert np.array_equal(one.objectives, two.objectives, equal_nan=True)
    assert np.array_equal(one.constraints, two.constraints, equal_nan=True)
    with pytest.raises(InputError, match="workers"):
        pareto_front(_f, _g, [(0.1, 1), (0.1, 1)], eps, workers=0)
