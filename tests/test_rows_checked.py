"""Every row of `mechtol reproduce` that compares with the papers has its check.

A `match` row's value is asserted against the paper's printed digits (written here, with the
place they are printed); a `differs` or `explained` row's value against a computation of this
file or of the test named in CHECKS, written from the paper and the geometry, not from the
case's code. `test_every_compared_row_has_its_check` keeps it so for rows added later.
"""

import ast
import re
from pathlib import Path

import numpy as np
import pytest
from conftest import row
from scipy.optimize import minimize

from mechtol.cases import CASES

C_UM = 10.0  # C = 10 µm in all three sections of both papers

# (case, the start of a row's quantity) -> the test that checks it
CHECKS = {
    ("damper", "M_max"): "test_damper_m_max",
    ("damper", "J_p from the model"): "test_damper_jacobian_is_the_printed_matrix",
    ("damper", "M/M_max minimising RI1"): "test_damper_ri1_minimiser",
    ("damper", "RI2 against M"): "test_damper_jacobian_is_the_printed_matrix",
    ("damper", "M/M_max, worst-case"): "test_damper_ri2_increasing_and_chen_parkinson_point",
    ("damper", "C_d at M/M_max"): "test_damper_ri2_increasing_and_chen_parkinson_point",
    ("damper", "fig. 7: ellipse at the RI1"): "test_damper_fig7_claim_is_reported_false",
    ("damper", "fig. 7: the smaller M"): "test_damper_fig7_size_claim",
    ("2r", "eq. 11 closed form"): "test_2r_eq11_is_sigma_max_of_the_stacked_jacobian",
    ("2r", "eq. 11: RI2 isocontours"): "test_eq_11s_isocontours_are_the_printed_ellipses",
    ("2r", "the RI2 minimum is a set"): "test_2r_eq11_and_the_optimal_set",
    ("2r", "minimum RI2"): "test_2r_eq11_and_the_optimal_set",
    ("2r", "radius of C_rob"): "test_2r_eq11_and_the_optimal_set",
    ("2r", "l1_opt"): "test_2r_dexterous_robust_manipulator",
    ("2r", "l2_opt"): "test_2r_dexterous_robust_manipulator",
    ("2r", "most restrictive ellipse"): "test_2r_caro_tb_from_its_closed_form",
    ("2r", "Δl1 (Caro-TB)"): "test_2r_caro_tb_from_its_closed_form",
    ("2r", "Δl2 (Caro-TB)"): "test_2r_caro_tb_from_its_closed_form",
    ("2r", "Δl1 + Δl2"): "test_2r_caro_tb_from_its_closed_form",
    ("2r", "Caro-TB box has no reject"): "test_2r_caro_tb_from_its_closed_form",
    ("2r", "the design sensitivity ellipsoids intersect"): (
        "test_the_ellipsoids_share_the_2l_unit_points_and_for_the_3r_whole_circles"
    ),
    ("3r", "the design sensitivity ellipsoids intersect"): (
        "test_the_ellipsoids_share_the_2l_unit_points_and_for_the_3r_whole_circles"
    ),
    ("par2", "each cylindroid of eq. 23"): "test_par2_cylindroids_have_six_infinite_axes",
    ("par2", "the ε vector's joint bounds"): "test_par2_epsilon_vector_reverses_q2s_bounds",
    ("2r", "Zhu-TB includes some rejects"): (
        "test_zhu_tb_includes_rejects_on_both_arms_of_the_paper"
    ),
    ("3r", "eq. 15 = analytic J"): "test_3r_eq15_from_an_own_forward_model",
    ("3r", "paper design (1.75, 2.5, 3.25, 2.5) reaches"): "test_3r_paper_design_does_not_reach_p3",
    ("3r", "paper design minimises RI2"): "test_3r_minimiser_is_not_unique_and_reaches_sqrt5",
    ("3r", "RI2 minimiser is unique"): "test_3r_minimiser_is_not_unique_and_reaches_sqrt5",
    ("3r", "most restrictive ellipsoid"): "test_3r_caro_tb_at_p1_from_its_closed_form",
    ("3r", "Δd2 (Caro-TB"): "test_3r_caro_tb_at_p1_from_its_closed_form",
    ("3r", "Δr2 (Caro-TB"): "test_3r_caro_tb_at_p1_from_its_closed_form",
    ("3r", "Δd3 (Caro-TB"): "test_3r_caro_tb_at_p1_from_its_closed_form",
    ("3r", "Δd2 + Δr2 + Δd3"): "test_3r_caro_tb_at_p1_from_its_closed_form",
    ("3r", "Caro-TB box at cos θ2 = 1"): "test_3r_printed_box_rows",
    ("3r", "Caro-TB sign constraints"): "test_3r_printed_box_rows",
    ("3r", "the printed box at P1"): "test_3r_printed_box_rows",
    ("3r", "the printed sign of u2"): (
        "test_the_printed_sign_of_u2_is_a_free_choice_under_the_recovered_assumption"
    ),
    ("3r", "Zhu-TB includes some rejects"): (
        "test_zhu_tb_includes_rejects_on_both_arms_of_the_paper"
    ),
    ("par2", "S_w of eqs 6-8"): "test_par2_sw_readings_of_eqs_6_to_8",
    ("par2", "S_w swept by C"): (
        "test_numerical_area_equals_an_independent_raster_of_the_inverse_model"
    ),
    ("par2", "Table 1's design meets κ_J ≤ 5"): "test_par2_kappa_over_the_workspace",
    ("par2", "Table 1's design inside the bounds"): (
        "test_the_three_sets_of_sec_3_bounds_and_table_1"
    ),
    ("par2", "ε-constraint optimum"): "test_par2_epsilon_constraint_optima_beat_a_grid",
    ("par2", "FKM"): "test_par2_fkm_coefficients_derived_from_eqs_2_and_3",
    ("par2", "J_q11 of eq. 11"): "test_jq11_of_eq11_has_cos_for_sin",
    ("par2", "J_q22 of eq. 11"): "test_eq_11s_jq22_and_jx_are_the_derivatives_of_eqs_2_and_3",
    ("par2", "J_x of eq. 11"): "test_eq_11s_jq22_and_jx_are_the_derivatives_of_eqs_2_and_3",
    ("par2", "Type 3 singularity"): (
        "test_type_3_is_out_of_reach_because_no_arm_meets_its_forearm_in_the_ranges"
    ),
    ("par2", "eq. 18 is the sensitivity"): (
        "test_eq18_agrees_with_the_closed_loop_only_along_the_forearms"
    ),
    ("par2", "eigenvalue floor λ̂"): "test_par2_eigenvalue_floor_of_eq_26",
    ("par2", "the eigenvalues of S"): "test_par2_eigenvalue_rows",
    ("par2", "eq. 18 (real link directions)"): "test_symmetric_posture_has_the_printed_eigenvalues",
    ("par2", "Table 2: paper method on eq. 18"): "test_par2_boxes_from_an_own_caro_and_brahmia_tb",
    ("par2", "Table 2: Caro-TB on Ŝ along"): "test_par2_table2_rows",
    ("par2", "Table 2: Caro-TB on Ŝ at the recovered"): "test_par2_table2_rows",
    ("par2", "Table 2's signs"): (
        "test_the_fitted_angles_give_table_2s_magnitudes_not_its_signs_nor_a_posture"
    ),
    ("par2", "Table 2 gives D1, d1, D2, d2"): "test_par2_table2_rows",
    ("par2", "Table 3, Lb1, Lb2 reduced: Brahmia-TB"): (
        "test_par2_boxes_from_an_own_caro_and_brahmia_tb"
    ),
    ("par2", "Table 3, D1, D2 reduced: Brahmia-TB"): (
        "test_par2_boxes_from_an_own_caro_and_brahmia_tb"
    ),
    ("par2", "Table 2 (Caro-TB on Ŝ) under the closed"): (
        "test_par2_boxes_from_an_own_caro_and_brahmia_tb"
    ),
    ("par2", "Table 3, Lb1, Lb2 reduced (Brahmia-TB)"): (
        "test_par2_closed_loop_tables_at_the_symmetric_posture"
    ),
    ("par2", "Table 3, D1, D2 reduced (Brahmia-TB)"): (
        "test_par2_boxes_from_an_own_caro_and_brahmia_tb"
    ),
    ("par2", "ΔC_mean of Table 3's box"): "test_par2_dc_mean_from_an_own_monte_carlo",
    ("par2", "ΔC_mean change at the 13 postures"): "test_par2_dc_mean_from_an_own_monte_carlo",
    ("par2", "Table 2 box: error ≤ 10 µm under eq. 18"): (
        "test_the_printed_boxes_under_eq_18_at_the_symmetric_posture"
    ),
    ("par2", "Table 3 box, Lb1, Lb2 reduced: error"): (
        "test_the_printed_boxes_under_eq_18_at_the_symmetric_posture"
    ),
    ("par2", "Table 3 box, D1, D2 reduced: error"): (
        "test_the_printed_boxes_under_eq_18_at_the_symmetric_posture"
    ),
    ("par2", "eq. 18's columns are eq. 16's"): (
        "test_eq_18_clashes_with_eq_16_in_branch_2s_x_entries"
    ),
    ("par2", "the 0.5 µm floor alone"): "test_par2_floor_over_the_workspace",
    ("par2", "Table 2 box (Caro-TB, modified)"): "test_par2_published_boxes_by_the_circle_model",
    ("par2", "Table 3 box (Lb1"): "test_par2_published_boxes_by_the_circle_model",
    ("par2", "Table 3 box (D1"): "test_par2_published_boxes_by_the_circle_model",
    ("par2", "paper method on eq. 18 at the 13"): "test_par2_published_boxes_by_the_circle_model",
    ("par2", "paper method on the closed-loop"): "test_par2_published_boxes_by_the_circle_model",
    ("par2", "Table 2 box: error ≤ 10 µm at the symmetric critical"): (
        "test_table_2_box_at_the_symmetric_critical_posture_against_the_circle_model"
    ),
}


def _test_names() -> set[str]:
    names = set()
    for path in Path(__file__).parent.glob("test_*.py"):
        tree = ast.parse(path.read_text("utf-8"))
        names |= {n.name for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)}
    return names


def test_every_compared_row_has_its_check(reports):
    names = _test_names()
    for (case, start), test in CHECKS.items():
        assert test in names, f"{test} (for {case}: {start!r}) is not a test"
        assert any(r.quantity.startswith(start) for r in reports(case).rows), (case, start)
    for case in CASES:
        for r in reports(case).rows:
            if r.status != "info":
                assert any(c == case and r.quantity.startswith(s) for c, s in CHECKS), (
                    f"{case}: no check for the {r.status} row {r.quantity!r}"
                )


def _numbers(text: str) -> list[float]:
    return [float(v) for v in re.findall(r"-?\d+\.\d+", text)]


# ---------------------------------------------------------------- damper (sec. 3)
def _damper(alpha: np.ndarray, lnF0: complex = 0.0, lnw: complex = 0.0):
    """X0 and φ of M ẍ + Cd ẋ = F0 sin ωt (sec. 3: F0 = 10 N, ω = 2π rad/s, X0 = 0.1 m sets
    Cd for each M = α M_max), as functions of ln F0 and ln ω (relative variations)."""
    F0, w, X0 = 10.0, 2 * np.pi, 0.1
    M = alpha * F0 / (w**2 * X0)
    Cd = F0 / (w * X0) * np.sqrt(1 - alpha**2)
    F, om = F0 * np.exp(lnF0), w * np.exp(lnw)
    return F / (om * np.sqrt((M * om) ** 2 + Cd**2)), np.arctan(Cd / (M * om))


def test_damper_jacobian_is_the_printed_matrix(reports):
    """Sec. 3 prints J = [[1, -1-α²], [0, α√(1-α²)]] for (X0, φ) against relative (F0, ω),
    X0 relative too: derived here by complex steps of the damper's own equations (φ's sign
    depends on its convention, so |J| is compared), and RI2 = σmax of it increases from √2
    to √5 (fig. 6)."""
    from mechtol.cases.damper import jacobian_at

    h = 1e-30
    for alpha in (0.1, 0.3, np.sqrt(2 / 7), 0.7, 0.95):
        X0 = _damper(alpha)[0]
        cols = [_damper(alpha, lnF0=1j * h), _damper(alpha, lnw=1j * h)]
        J = np.array([[c[0].imag / h / X0 for c in cols], [c[1].imag / h for c in cols]])
        printed = [[1, -1 - alpha**2], [0, alpha * np.sqrt(1 - alpha**2)]]
        assert np.abs(J) == pytest.approx(np.abs(printed), abs=1e-12)
        assert np.abs(jacobian_at(alpha)) == pytest.approx(np.abs(printed), abs=1e-12)
    a = np.linspace(1e-3, 1 - 1e-3, 999)
    ri2 = [np.linalg.norm([[1, -1 - x**2], [0, x * np.sqrt(1 - x**2)]], 2) for x in a]
    assert np.all(np.diff(ri2) > 0)
    assert ri2[0] == pytest.approx(np.sqrt(2), abs=1e-3)
    assert ri2[-1] == pytest.approx(np.sqrt(5), abs=1e-2)
    r = row(reports("damper"), "RI2 against M")
    lo, hi = _numbers(r.mechtol)[:2]
    assert np.sqrt(2) - 1e-4 <= lo < hi <= np.sqrt(5) and r.status == "match"


# ---------------------------------------------------------------- 2R (sec. 5.1)
P2R = np.array([(1.0, 5.0), (2.0, 7.0), (3.0, 7.0), (4.0, 6.0)])  # sec. 5.1.1: P1..P4


def _cos_theta2(l1: float, l2: float) -> np.ndarray:  # law of cosines at each point
    return (np.sum(P2R**2, axis=1) - l1**2 - l2**2) / (2 * l1 * l2)


def test_2r_eq11_is_sigma_max_of_the_stacked_jacobian(reports):
    """Eq. 11: RI2² = n + |Σ cos θ2i| for the stacked Jacobian ∂E/∂(l1, l2) of eq. 10, here
    from the 2R's own Jacobian [[cos θ1, cos θ12], [sin θ1, sin θ12]] at both elbows."""
    rng = np.random.default_rng(3)
    for l1, l2 in rng.uniform(3, 7, (20, 2)):
        c2 = _cos_theta2(l1, l2)
        if np.any(np.abs(c2) > 1):
            continue
        for elbow in (1, -1):
            t2 = elbow * np.arccos(c2)
            t1 = np.arctan2(P2R[:, 1], P2R[:, 0]) - np.arctan2(
                l2 * np.sin(t2), l1 + l2 * np.cos(t2)
            )
            J = np.concatenate([
                [[np.cos(a), np.cos(a + b)], [np.sin(a), np.sin(a + b)]] for a, b in zip(t1, t2)
            ])  # fmt: skip
            assert np.linalg.norm(J, 2) == pytest.approx(np.sqrt(4 + abs(c2.sum())), rel=1e-12)
    assert row(reports("2r"), "eq. 11 closed form").status == "match"


def test_2r_caro_tb_from_its_closed_form(reports):
    """Sec. 5.1.2 at D_opt = (√31.5, √15.75): the most restrictive ellipse is the one of the
    largest |θ2| (its small semi-axis C/√(2 + 2|cos θ2|)); Caro-TB's square box touches it at
    sign(V), Δl1 = Δl2 = C/√(2(1 + |cos θ2|)), printed 5.82 and 5.82, sum 11.64 (fig. 13); the
    box's worst corner error over P1..P4 is C, at P1."""
    rep = reports("2r")
    c2 = _cos_theta2(np.sqrt(31.5), np.sqrt(15.75))
    p1 = int(np.argmax(np.abs(c2)))
    assert p1 == 0 and np.degrees(np.arccos(c2[0])) == pytest.approx(118.49, abs=5e-3)
    assert "P1" in row(rep, "most restrictive ellipse").mechtol
    assert "118.49" in row(rep, "most restrictive ellipse").mechtol
    dl = C_UM / np.sqrt(2 * (1 + abs(c2[0])))
    for q, printed in (("Δl1 (Caro-TB)", "5.82"), ("Δl2 (Caro-TB)", "5.82")):
        r = row(rep, q)
        assert r.paper == printed and round(r.value, 2) == float(printed)
        assert r.value == pytest.approx(dl, rel=1e-6)
    total = row(rep, "Δl1 + Δl2")
    assert total.paper == "11.64" and total.value == pytest.approx(2 * dl, rel=1e-6)
    worst = dl * np.sqrt(2 + 2 * np.abs(c2)).max()  # ‖J s‖² = 2 + 2 s1 s2 cos θ2
    assert worst / C_UM == pytest.approx(1.0, abs=1e-6)
    assert _numbers(row(rep, "Caro-TB box has no reject").mechtol)[0] == pytest.approx(1.0)


# ---------------------------------------------------------------- 3R (sec. 5.2)
DESIGN_3R = (1.75, 2.5, 3.25, 2.5)  # sec. 5.2: d2, r2, d3, d4
P3R = np.array([(1, 1, 1), (2, -2, 3), (5, 6, 2), (-1, -4, 3), (2, 3, 5)], float)


def _forward_3r(q, d2, r2, d3, d4):
    """The end effector, own model: in frame 1 (d2 + A cos θ2, r2 + d4 sin θ3, -A sin θ2),
    A = d3 + d4 cos θ3, turned by θ1 about z."""
    t1, t2, t3 = q
    A = d3 + d4 * np.cos(t3)
    x1, y1, z1 = d2 + A * np.cos(t2), r2 + d4 * np.sin(t3), -A * np.sin(t2)
    return np.array([np.cos(t1) * x1 - np.sin(t1) * y1, np.sin(t1) * x1 + np.cos(t1) * y1, z1])


def _postures_3r():
    """Each reachable point's IK solutions (mechtol's), each checked by the own model."""
    from mechtol.errors import UnreachableTargetError
    from mechtol.models import orthogonal_3r_inverse

    out = {}
    for i, p in enumerate(P3R):
        try:
            qs = np.atleast_2d(orthogonal_3r_inverse(*DESIGN_3R, p))
        except UnreachableTargetError:
            continue
        for q in qs:
            assert _forward_3r(q, *DESIGN_3R) == pytest.approx(p, abs=1e-9)
        out[i] = qs
    return out


def test_3r_eq15_from_an_own_forward_model(reports):
    """Eq. 15, J = [[c1, -s1, c1 c2], [s1, c1, s1 c2], [0, 0, -s2]], is the derivative of the
    own forward model with respect to (d2, r2, d3) (complex steps), and mechtol's."""
    from mechtol import sensitivity
    from mechtol.models import orthogonal_3r

    h = 1e-30
    post = _postures_3r()
    assert sorted(post) == [0, 1, 3, 4]  # P3 is out of reach (row "paper design ... reaches")
    for qs in post.values():
        for q in qs:
            J = np.column_stack([
                _forward_3r(q, *(np.array(DESIGN_3R, complex) + 1j * h * np.eye(4)[k])).imag / h
                for k in range(3)
            ])  # fmt: skip
            c1, s1, c2, s2 = np.cos(q[0]), np.sin(q[0]), np.cos(q[1]), np.sin(q[1])
            eq15 = [[c1, -s1, c1 * c2], [s1, c1, s1 * c2], [0, 0, -s2]]
            assert J == pytest.approx(np.array(eq15), abs=1e-12)
    arm = orthogonal_3r(*DESIGN_3R, P3R[sorted(post)])
    q = arm.poses.values
    for Jm, (t1, t2) in zip(sensitivity(arm).jacobians, q[:, :2]):
        c1, s1, c2, s2 = np.cos(t1), np.sin(t1), np.cos(t2), np.sin(t2)
        assert Jm == pytest.approx(np.array([[c1, -s1, c1 * c2], [s1, c1, s1 * c2], [0, 0, -s2]]))
    assert row(reports("3r"), "eq. 15 = analytic J").status == "match"


def test_3r_caro_tb_at_p1_from_its_closed_form(reports):
    """With JᵀJ = [[1, 0, c], [0, 1, 0], [c, 0, 1]] (c = cos θ2), σmax = √(1 + |c|): P1's second
    IK solution (c = -0.9535) has the smallest small semi-axis of every posture; Caro-TB there
    gives Δd2 = Δd3 = C√(2/(3(2 + 2|c|))), Δr2 = C/√3 (printed 4.08, 5.77, 4.08; sum 13.9)."""
    rep = reports("3r")
    post = _postures_3r()
    c = {(i, k): np.cos(q[1]) for i, qs in post.items() for k, q in enumerate(qs)}
    assert max(c, key=lambda key: abs(c[key])) == (0, 1)  # P1, second solution
    cp1 = c[(0, 1)]
    assert cp1 == pytest.approx(-0.9535, abs=5e-5)
    assert "P1" in row(rep, "most restrictive ellipsoid").mechtol
    d = C_UM * np.sqrt(2 / (3 * (2 + 2 * abs(cp1))))
    for q in ("Δd2 (Caro-TB", "Δd3 (Caro-TB"):
        r = row(rep, q)
        assert r.paper == "4.08" and r.status == "differs"
        assert r.value == pytest.approx(d, rel=1e-6)
    r2 = row(rep, "Δr2 (Caro-TB")
    assert r2.paper == "5.77" and r2.status == "match" and round(r2.value, 2) == 5.77
    assert r2.value == pytest.approx(C_UM / np.sqrt(3), rel=1e-6)
    total = row(rep, "Δd2 + Δr2 + Δd3")
    assert total.paper == "13.9" and total.value == pytest.approx(2 * d + C_UM / np.sqrt(3))
    # the box touches the ellipsoid at sign(V) = (+, 0, −): ‖J u‖ = C there
    u = np.array([d, C_UM / np.sqrt(3), -d])
    JtJ = np.array([[1, 0, cp1], [0, 1, 0], [cp1, 0, 1]])
    assert np.sqrt(u @ JtJ @ u) == pytest.approx(C_UM, rel=1e-9)


# ---------------------------------------------------------------- PAR2 (Brahmia et al. 2022)
Y = np.array([0.275, 0.4, 0.6, 0.055] * 2)  # sec. 4: D_i, La_i, Lb_i, d_i (m)
FLOOR, K1, LO = 0.1021, 0.7, 0.5  # eq. 26's printed λ̂, Brahmia-TB's K1, |u_i| ≥ 0.5 µm
T2 = np.array([1.2507, 1.2606, 1.4611, 1.2535, 1.2549, 1.2426, 1.4611, 1.2563])  # Table 2
T3_LB = np.array([1.371879358, 1.409300567, 1.022807173, 1.398254927, 1.367378340,
                  1.293948264, 1.022806135, 1.423541509])  # Table 3, Lb1 and Lb2 reduced
T3_D = np.array([0.875535965, 1.394661933, 1.606111709, 1.375005988, 0.878460239,
                 1.365709043, 1.606113004, 1.376351467])  # Table 3, D1 and D2 reduced
T3_FIRST = np.array([1.250765609, 1.260668779, 1.46115230, 1.25357669, 1.2549431,
                     1.24262799, 1.461152396, 1.256372776])  # Table 3, first optimisation


def _own_box(J: np.ndarray, fixed: dict[int, float] | None = None) -> np.ndarray:
    """Caro-TB on Ŝ (eigenvalues floored at λ̂ = 0.1021), from its definition: max Σ log u_i
    on the ellipsoid (s∘u)ᵀ Ŝ (s∘u) = C², u_i ≥ 0.5 µm, s = sign of Ŝ's leading eigenvector;
    ``fixed`` entries held (Brahmia-TB's reduced tolerances)."""
    lam, P = np.linalg.eigh(J.T @ J)
    S = (P * np.maximum(lam, FLOOR)) @ P.T
    s = np.where(np.linalg.eigh(S)[1][:, -1] >= 0, 1.0, -1.0)
    fixed = fixed or {}
    free = [i for i in range(8) if i not in fixed]

    def u_of(y):
        u = np.zeros(8)
        u[free] = np.exp(y)
        for i, v in fixed.items():
            u[i] = v
        return s * u

    best = None
    for start in (1.2, 0.9, 0.6):
        r = minimize(
            lambda y: -y.sum(), np.full(len(free), np.log(start)), method="SLSQP",
            bounds=[(np.log(LO), None)] * len(free),
            constraints=[{"type": "eq", "fun": lambda y: u_of(y) @ S @ u_of(y) - C_UM**2}],
            options={"ftol": 1e-14, "maxiter": 1000},
        )  # fmt: skip
        if r.success and (best is None or r.fun < best.fun):
            best = r
    return np.abs(u_of(best.x))


def _brahmia(J: np.ndarray, reduce: tuple[int, ...]) -> np.ndarray:
    first = _own_box(J)  # sec. 4.1: reduce by K1, then enlarge the others
    return _own_box(J, {i: K1 * first[i] for i in reduce})


def _eq18_printed(q1, q2, p1, p2):
    """Eq. 18 as printed (sec. 4), rows x and z, columns D1 La1 Lb1 d1 D2 La2 Lb2 d2."""
    return np.array([
        [1, np.cos(q1), -np.cos(p1), -1, -1, -np.cos(q2), np.cos(p2), 1],
        [0, -np.sin(q1), -np.sin(p1), 0, 0, -np.sin(q2), -np.sin(p2), 0],
    ])  # fmt: skip


def test_par2_boxes_from_an_own_caro_and_brahmia_tb(reports):
    """The boxes of the Table 2/3 rows, recomputed by an own Caro-TB and Brahmia-TB (SLSQP on
    the definitions of sec. 4 and eqs 26-29): at the symmetric posture on eq. 18, at the fitted
    angles on the printed eq. 18, and at the symmetric posture on the closed-loop Jacobian."""
    from mechtol.cases.par2.tables import FIT_ANGLES, symmetric_posture
    from mechtol.models import par2_closed_loop_jacobian, par2_jy

    rep = reports("par2")
    q = symmetric_posture()
    cases = (
        ("Table 2: paper method on eq. 18 at the symmetric posture, with the",
         par2_jy(q, Y)[0], ()),
        ("Table 3, Lb1, Lb2 reduced: Brahmia-TB", _eq18_printed(*FIT_ANGLES), (2, 6)),
        ("Table 3, D1, D2 reduced: Brahmia-TB", _eq18_printed(*FIT_ANGLES), (0, 4)),
        ("Table 2 (Caro-TB on Ŝ) under the closed", par2_closed_loop_jacobian(q, Y)[0], ()),
        ("Table 3, D1, D2 reduced (Brahmia-TB)", par2_closed_loop_jacobian(q, Y)[0], (0, 4)),
    )
    for start, J, reduce in cases:
        own = _brahmia(J, reduce) if reduce else _own_box(J)
        r = row(rep, start)
        assert _numbers(r.mechtol)[:8] == pytest.approx(own, abs=2e-4), start
        printed = T2 if "Table 2" in start else (T3_LB if 2 in reduce else T3_D)
        assert r.value == pytest.approx(np.abs(own - printed).max(), abs=2e-4), start
        assert r.status == ("explained" if np.abs(own / printed - 1).max() <= 0.01 else "differs")


def test_par2_eigenvalue_floor_of_eq_26(reports):
    """Eq. 26: λ̂ = C²/(K2‖Ŷ‖²) with K2 = 0.03 and the sec. 4 lengths (m): 2.78e-9, not the
    printed 0.1021 (a dimensionless ratio, so any length unit gives the same)."""
    r = row(reports("par2"), "eigenvalue floor λ̂")
    own = (10e-6) ** 2 / (0.03 * float(Y @ Y))
    assert r.paper == "0.1021" and r.status == "differs"
    assert r.value == pytest.approx(own, rel=1e-12)
    assert (10e-3) ** 2 / (0.03 * float((Y * 1e3) @ (Y * 1e3))) == pytest.approx(own, rel=1e-12)


def _mean_error(J: np.ndarray, box: np.ndarray, n: int = 100_000) -> tuple[float, float]:
    u = np.random.default_rng(11).uniform(-1, 1, (n, 8)) * box
    each = np.linalg.norm(np.einsum("kij,sj->ksi", J, u), axis=2).mean(axis=0)
    return float(each.mean()), float(each.std(ddof=1) / np.sqrt(n))


def test_par2_dc_mean_from_an_own_monte_carlo(reports):
    """ΔC_mean of Table 3's boxes (sec. 4.2) at mechtol's 13 postures: an own Monte Carlo
    (other samples, five times as many) of the mean ‖J u‖, u uniform in the box, J = eq. 18
    from the link directions (tested in test_par2.py) or the closed-loop Jacobian."""
    from mechtol.cases.par2.case import postures
    from mechtol.models import par2_closed_loop_jacobian, par2_jy

    rep = reports("par2")
    Q = postures()
    for model, J in (("eq. 18", par2_jy(Q, Y)), ("closed loop", par2_closed_loop_jacobian(Q, Y))):
        m, se = zip(*(_mean_error(J, b) for b in (T3_FIRST, T3_LB, T3_D)))
        if model == "eq. 18":
            for label, k in (("first", 0), ("Lb1", 1), ("D1", 2)):
                r = row(rep, f"ΔC_mean of Table 3's box, {label}")
                theirs = float(re.search(r"standard error (\S+) µm", r.note).group(1))
                # two independent estimates of one mean: within 4 standard errors
                assert abs(r.value - m[k]) <= 4 * np.hypot(theirs, se[k]), label
                assert r.mechtol == f"{r.value:.4f}" and r.status == "differs"
        for label, k in (("Lb1", 1), ("D1", 2)):
            r = row(rep, f"ΔC_mean change at the 13 postures ({model}), {label}")
            assert r.value == pytest.approx((m[k] / m[0] - 1) * 100, abs=0.3)
            assert r.status == "differs"


def _circle(q: np.ndarray, y: np.ndarray) -> np.ndarray:
    """C from the two circles of radius Lb_i about A_i ∓ d_i x (the lower intersection), with
    A1 = (D1 + La1 cos q1, La1 sin q1), A2 = (-D2 + La2 cos q2, La2 sin q2) (correction 0)."""
    c1 = np.column_stack([y[0] + y[1] * np.cos(q[:, 0]) - y[3], y[1] * np.sin(q[:, 0])])
    c2 = np.column_stack([-y[4] + y[5] * np.cos(q[:, 1]) + y[7], y[5] * np.sin(q[:, 1])])
    v = c2 - c1
    dist = np.linalg.norm(v, axis=1)
    a = (y[2] ** 2 - y[6] ** 2 + dist**2) / (2 * dist)
    h = np.sqrt(y[2] ** 2 - a**2)
    e = v / dist[:, None]
    mid = c1 + a[:, None] * e
    cand = mid + h[:, None] * np.column_stack([-e[:, 1], e[:, 0]]) * np.array([[1], [-1]])[:, None]
    return np.where((cand[0][:, 1] < cand[1][:, 1])[:, None], cand[0], cand[1])


def _worst(Q: np.ndarray, box_um: np.ndarray) -> tuple[float, float]:
    """Worst linear (central differences of the circle model) and full-model (the circle
    model at the corner) error over every corner and posture, µm."""
    h = 1e-7
    J = np.stack(
        [(_circle(Q, Y + h * e) - _circle(Q, Y - h * e)) / (2 * h) for e in np.eye(8)], axis=2
    )
    S = np.array(np.meshgrid(*[[-1.0, 1.0]] * 8)).reshape(8, -1).T * box_um * 1e-6
    linear = np.linalg.norm(np.einsum("kij,sj->ksi", J, S), axis=2).max()
    C0 = _circle(Q, Y)
    full = max(np.linalg.norm(_circle(Q, Y + s) - C0, axis=1).max() for s in S)
    return linear * 1e6, full * 1e6


def test_par2_published_boxes_by_the_circle_model(reports):
    """Each box of the validation rows, at every corner of the 13 postures and of the grid,
    by an own circle-intersection model of C (and its central differences)."""
    from mechtol.cases.par2.case import dense_postures, postures

    rep = reports("par2")
    Q13, Qd = postures(), dense_postures()
    assert _circle(Q13, Y) == pytest.approx(rep.data["X"], abs=1e-12)  # the same postures
    boxes = {
        "Table 2 box (Caro-TB, modified)": T2,
        "Table 3 box (Lb1": T3_LB,
        "Table 3 box (D1": T3_D,
        "paper method on the closed-loop": rep.data["comparison"][1].box.tolerances * 1e6,
    }
    for start, box in boxes.items():
        r = row(rep, start)
        lin13, full13, lind, fulld = _numbers(r.mechtol)[:4]
        own13, ownd = _worst(Q13, box), _worst(Qd, box)
        assert (lin13, full13) == pytest.approx(own13, abs=2e-3), start
        assert (lind, fulld) == pytest.approx(ownd, abs=2e-3), start
        assert r.value == pytest.approx(ownd[1], abs=1e-6)
        assert r.status == "differs" and ownd[1] > 10
    # the paper's method on eq. 18 at the 13 postures: its box is mechtol's; its errors here
    r = row(rep, "paper method on eq. 18 at the 13")
    assert r.status == "differs" and _numbers(r.mechtol)[3] > 10


def _sw_eq6(Dd, La, Lb, reading):
    """Eq. 6 with eq. 8 (sec. 2.3): S_w = ½ ∫ (L_max² - L_min²) dθ over eq. 7's θ ∈ [4π/3, 5π/3],
    L² = ((D-d)/2)² + La² + Lb² - 2 La Lb cos(q1 + ψ1) + (D - d)(La cos q1 - Lb cos ψ1) at the
    elbow limits q1 + ψ1 = π/6 and 11π/12 of eq. 7, the offset term as each reading takes it."""
    lo, hi = np.pi / 6, 11 * np.pi / 12

    def L2(elbow, q1):
        off = 0.0 if q1 is None else Dd * (La * np.cos(q1) - Lb * np.cos(elbow - q1))
        return (Dd / 2) ** 2 + La**2 + Lb**2 - 2 * La * Lb * np.cos(elbow) + off

    if reading == "extremes":
        q = np.linspace(19 * np.pi / 12, 2 * np.pi, 20001)
        return 0.5 * np.pi / 3 * (L2(hi, q).max() - L2(lo, q).min())
    q1 = {"no-offset": None, "q1-min": 19 * np.pi / 12, "q1-max": 2 * np.pi}[reading]
    return 0.5 * np.pi / 3 * (L2(hi, q1) - L2(lo, q1))


def test_par2_sw_readings_of_eqs_6_to_8(reports):
    """The four readings of eqs 6-8 at Table 1's dimensions, none of which gives 0.7477 m²."""
    rep = reports("par2")
    for reading in ("no-offset", "q1-min", "q1-max", "extremes"):
        r = row(rep, f"S_w of eqs 6-8 at Table 1's dimensions, reading '{reading}'")
        assert r.paper == "0.7477" and r.status == "differs"
        assert r.value == pytest.approx(_sw_eq6(0.44, 0.4, 0.6, reading), rel=1e-6), reading


def _kappa(q: np.ndarray, C: np.ndarray) -> np.ndarray:
    """κ_J of eq. 9, cond(J_q⁻¹ J_x), eq. 12's rows from the geometry: J_x rows B_i - A_i,
    J_q = diag(-(B_i - A_i) · ∂A_i/∂q_i) (the signs do not change κ)."""
    kap = np.empty(len(q))
    for k, ((q1, q2), c) in enumerate(zip(q, C)):
        A = [np.array([Y[0] + Y[1] * np.cos(q1), Y[1] * np.sin(q1)]),
             np.array([-Y[4] + Y[5] * np.cos(q2), Y[5] * np.sin(q2)])]  # fmt: skip
        B = [c + np.array([Y[3], 0.0]), c - np.array([Y[7], 0.0])]
        dA = [Y[1] * np.array([-np.sin(q1), np.cos(q1)]),
              Y[5] * np.array([-np.sin(q2), np.cos(q2)])]  # fmt: skip
        Jx = np.array([B[0] - A[0], B[1] - A[1]])
        Jq = np.diag([-(B[i] - A[i]) @ dA[i] for i in range(2)])
        kap[k] = np.linalg.cond(np.linalg.solve(Jq, Jx))
    return kap


def test_par2_kappa_over_the_workspace(reports):
    """Sec. 3: "κ_J ≤ 5" over Table 1's workspace. Its largest κ_J over the n = 160 grid of
    the eq. 7 workspace, from the own circle model and eq. 12, is 6.31 (row: differs)."""
    from mechtol.models import par2_workspace

    ws = par2_workspace(0.44, 0.4, 0.6, n=160)
    own = _kappa(ws.q, _circle(ws.q, Y))
    r = row(reports("par2"), "Table 1's design meets κ_J ≤ 5")
    assert r.value == pytest.approx(own.max(), rel=1e-9) and r.status == "differs"
    assert own.max() > 5 and np.mean(own <= 5) > 0.9


def test_par2_epsilon_constraint_optima_beat_a_grid(reports):
    """Each ε-constraint optimum (sec. 3, three sets of bounds, two S_w criteria) keeps
    max κ_J ≤ 5 inside its bounds, and no point of an 8 × 8 × 8 grid of the bounds that keeps
    it has a larger S_w (to 0.5 %)."""
    from mechtol.cases.par2.constants import BOUNDS
    from mechtol.models import par2_sw_eq6, par2_workspace

    designs = reports("par2").data["design"]["designs"]
    crits = {
        "numerical S_w": lambda x: par2_workspace(*x, n=40).area,
        "eq. 6 S_w ('extremes')": lambda x: par2_sw_eq6(*x, "extremes"),
    }
    for label, box in BOUNDS.items():
        grid = np.array(np.meshgrid(*[np.linspace(lo, hi, 8) for lo, hi in box])).reshape(3, -1).T
        feasible = [x for x in grid if par2_workspace(*x, n=40).max_kappa <= 5]
        for crit, f in crits.items():
            d = designs[(label, crit)]
            assert par2_workspace(*d.x, n=40).max_kappa <= 5 + 1e-9
            assert all(lo - 1e-9 <= v <= hi + 1e-9 for v, (lo, hi) in zip(d.x, box))
            assert d.objective == pytest.approx(f(d.x), rel=1e-9)
            best = max((f(x) for x in feasible), default=-np.inf)
            assert d.objective >= best * (1 - 5e-3), (label, crit)
            r = row(reports("par2"), f"ε-constraint optimum, {crit}, max κ_J ≤ 5, bounds of "
                    f"the {label}")  # fmt: skip
            assert r.status == "differs"  # no reading reaches Table 1's 0.440/0.400/0.600 m


def test_par2_fkm_coefficients_derived_from_eqs_2_and_3(reports):
    """Eqs 4-5 in the FKM section's own angles (q1' = -q1, q2' = q2 + π): eq. 2 minus eq. 3
    gives x = a z + b and eq. 2 then α z² + β z + γ = 0, derived here by hand; the minus root
    is C of the circle model. Each row's value is the printed formula's deviation from it."""
    from mechtol.cases.par2.case import postures

    rep = reports("par2")
    Q = postures()
    D, d, La, Lb = 0.55, 0.11, 0.4, 0.6
    q1, q2 = -Q[:, 0], Q[:, 1] + np.pi
    c1, s1, c2, s2 = np.cos(q1), np.sin(q1), np.cos(q2), np.sin(q2)
    m1, n1 = D / 2 + La * c1 - d / 2, -La * s1  # B1's circle centre, A1 - d/2 x
    m2, n2 = -D / 2 - La * c2 + d / 2, -La * s2  # x_A2 = -D/2 - La cos q2', + d/2
    a = -(n1 - n2) / (m1 - m2)
    b = (m1**2 - m2**2 + n1**2 - n2**2) / (2 * (m1 - m2))
    c = b - m1
    alpha, beta, gamma = a**2 + 1, 2 * (a * c - n1), c**2 + n1**2 - Lb**2
    z = (-beta - np.sqrt(beta**2 - 4 * alpha * gamma)) / (2 * alpha)
    assert np.column_stack([a * z + b, z]) == pytest.approx(_circle(Q, Y), abs=1e-12)

    def rel(p, q):
        return np.abs(p - q).max() / np.abs(q).max()

    M = D - d + La * (c1 + c2)
    assert rel(La * (s1 - s2) / M, a) < 1e-12  # a as printed
    assert row(rep, "FKM: a").status == "match"
    nz = np.abs(b) > 1e-9  # b = 0 at a symmetric posture
    assert row(rep, "FKM: b").value == pytest.approx(2.0, abs=1e-9)  # printed = 2 × derived
    assert (La * (c1 - c2) * (D - d) / M)[nz] / b[nz] == pytest.approx(2.0, abs=1e-9)
    assert rel(b - La * c1 - (D - d) / 2, c) < 1e-12 and row(rep, "FKM: c").status == "match"
    assert row(rep, "FKM: α").value == pytest.approx(rel(a + 1, alpha), rel=1e-9)
    assert row(rep, "FKM: β").value == pytest.approx(rel(2 * a * c + 2 * La * c1, beta), rel=1e-9)
    assert row(rep, "FKM: γ").value == pytest.approx(rel(c**2 + (La * c1) ** 2, gamma), rel=1e-9)
    xa2 = row(rep, "FKM: x_A2")  # printed x_A2 = -D/2 - La cos q1 for -D/2 - La cos q2
    assert xa2.value == pytest.approx(np.abs(La * (c1 - c2)).max(), rel=1e-12)
    bp = 2 * b  # eqs 4-5 entirely as printed: b twice, α, β, γ as printed, c from b
    cp = bp - La * c1 - (D - d) / 2
    disc = (2 * a * cp + 2 * La * c1) ** 2 - 4 * (a + 1) * (cp**2 + (La * c1) ** 2)
    assert row(rep, "FKM, eqs 4-5 as printed").value == pytest.approx(np.mean(disc < 0))
    for start in ("FKM, eqs 4-5", "FKM: x_A2", "FKM: b", "FKM: α", "FKM: β", "FKM: γ"):
        assert row(rep, start).status == "differs"


def test_the_ellipsoids_share_the_2l_unit_points_and_for_the_3r_whole_circles(reports):
    """Caro et al. sec. 4: "the design sensitivity ellipsoids intersect at 2^l points" (unit
    columns: a unit variation moves the end effector by one).  2R (own Jacobians at D_opt):
    uᵀSᵢu = 1 for two poses gives 2 (c₁ − c₂) u1 u2 = 0, so u1 u2 = 0: the four ±e_i = 2^2
    points.  3R (eq. 15 at the own-checked postures): JᵀJ = I + c (E13 + E31), so every
    ellipsoid holds the circles |u| = 1 with u3 = 0 or u1 = 0: curves, 2l = 6 unit points."""
    l1, l2 = np.sqrt(31.5), np.sqrt(15.75)
    c2 = _cos_theta2(l1, l2)
    t2 = np.arccos(c2)
    t1 = np.arctan2(P2R[:, 1], P2R[:, 0]) - np.arctan2(l2 * np.sin(t2), l1 + l2 * np.cos(t2))
    S = [np.array([[1.0, np.cos(b)], [np.cos(b), 1.0]]) for b in t2]  # JᵀJ of [[c1, c12], …]
    J0 = np.array([[np.cos(t1[0]), np.cos(t1[0] + t2[0])], [np.sin(t1[0]), np.sin(t1[0] + t2[0])]])
    assert J0.T @ J0 == pytest.approx(S[0], abs=1e-12)
    assert len(set(np.round(c2, 9))) == 4  # distinct ellipses: they meet at u1 u2 = 0 only
    r = row(reports("2r"), "the design sensitivity ellipsoids intersect")
    assert r.status == "match" and r.value == 4
    t = np.linspace(0, 2 * np.pi, 50)
    for qs in _postures_3r().values():
        for q in qs:
            c = np.cos(q[1])
            S3 = np.array([[1, 0, c], [0, 1, 0], [c, 0, 1]])
            for u in (np.column_stack([np.cos(t), np.sin(t), 0 * t]),
                      np.column_stack([0 * t, np.cos(t), np.sin(t)])):  # fmt: skip
                assert np.einsum("ti,ij,tj->t", u, S3, u) == pytest.approx(1.0, abs=1e-12)
    r = row(reports("3r"), "the design sensitivity ellipsoids intersect")
    assert r.status == "differs" and r.value == 6 and "(u1, u2), (u2, u3)" in r.mechtol


def test_par2_cylindroids_have_six_infinite_axes(reports):
    """Sec. 4: "each cylindroid has two infinite principal axes".  S = J_yᵀJ_y (eq. 21) with
    eq. 18's 2 × 8 matrix has rank 2: six zero eigenvalues, six infinite axes (the appendix's
    own n − r)."""
    from mechtol.cases.par2.tables import FIT_ANGLES

    for angles in (FIT_ANGLES, (0.3, 2.0, 1.1, 4.0)):
        J = _eq18_printed(*angles)
        ev = np.linalg.eigvalsh(J.T @ J)
        assert int(np.sum(np.abs(ev) < 1e-12)) == 6
    r = row(reports("par2"), "each cylindroid of eq. 23")
    assert r.paper == "two" and r.value == 6 and r.status == "differs"


def test_par2_epsilon_vector_reverses_q2s_bounds(reports):
    """Sec. 3's ε vector [5, -19π/12, 2π, -17π/12, π, -0.07, 0.18, -0.20, 0.45, -0.20, 0.45]
    writes each range as (-low, high); its q2 pair gives 17π/12 ≤ q2 ≤ π, an empty range,
    where the problem has π ≤ q2 ≤ 17π/12."""
    eps = [5, -19 * np.pi / 12, 2 * np.pi, -17 * np.pi / 12, np.pi, -0.07, 0.18, -0.20, 0.45,
           -0.20, 0.45]  # fmt: skip
    pairs = [(-eps[i], eps[i + 1]) for i in range(1, len(eps), 2)]
    assert pairs[0] == pytest.approx((19 * np.pi / 12, 2 * np.pi))  # q1: as the problem's
    assert pairs[1][0] > pairs[1][1]  # q2: empty
    assert all(lo < hi for lo, hi in pairs[2:])  # the lengths: as the ε-constraint rows use
    r = row(reports("par2"), "the ε vector's joint bounds")
    assert r.status == "differs" and "empty" in r.mechtol
