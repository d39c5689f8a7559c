"""Case studies against the published numbers of Caro, Bennis & Wenger (2005).

Paper values are compared to the digits printed (tolerance = half a unit of the
last printed digit); closed-form values are labelled as such.
"""

import numpy as np
import pytest
from conftest import row

from mechtol.cases import CASES, get_case


def test_every_case_has_paper_values_and_a_title():
    assert set(CASES) == {"damper", "2r", "3r", "par2"}
    for mod in CASES.values():
        assert mod.TITLE and mod.REFERENCE
    with pytest.raises(KeyError, match="known cases: damper, 2r, 3r, par2"):
        get_case("puma")


# ---------------------------------------------------------------- damper (sec. 3)
def test_damper_m_max(reports):
    # paper, sec. 3 (text under fig. 6): M_max = 2.533 kg (4 digits printed)
    r = row(reports("damper"), "M_max")
    assert r.status == "match" and r.value == pytest.approx(2.533, abs=5e-4)
    assert r.value == pytest.approx(10 / (4 * np.pi**2 * 0.1), rel=1e-12)  # closed form F0/(ω²X0)


def test_damper_ri1_minimiser(reports):
    # closed form (independent derivation): cond + 1/cond = (2+3α²)/(α√(1-α²)), min at √(2/7)
    r = row(reports("damper"), "M/M_max minimising RI1")
    assert r.value == pytest.approx(np.sqrt(2 / 7), abs=1e-6)
    # paper, sec. 3 / fig. 5: 0.54 — differs by 0.0055 from the exact minimiser, explained
    assert r.status == "differs" and "√(2/7)" in r.note


def test_damper_ri2_increasing_and_chen_parkinson_point(reports):
    rep = reports("damper")
    assert row(rep, "RI2 against M").status == "match"  # paper, fig. 6: increasing in M
    # paper, sec. 3: the ±10 % worst-case algorithm converges on M/M_max = 1/2, Cd = 13.78 N s/m
    assert row(rep, "M/M_max, worst-case").value == pytest.approx(0.5, abs=1e-6)
    assert row(rep, "M/M_max, worst-case").status == "explained"  # the bound of an assumed
    # objective, not a finding (issue 29)
    cd = row(rep, "C_d at M/M_max = 1/2")
    assert cd.status == "match" and cd.value == pytest.approx(13.78, abs=5e-3)
    # closed form: Cd = F0/(ω X0) √(1 - α²) at α = 1/2
    assert cd.value == pytest.approx(10 / (2 * np.pi * 0.1) * np.sqrt(0.75), rel=1e-6)


def test_damper_fig7_size_claim(reports):
    # closed form: the minor semi-axis 1/σmax shrinks as α → 1, the area π/(α√(1-α²)) only
    # below α = 1/√2
    r = row(reports("damper"), "fig. 7: the smaller M, the larger the ellipse")
    assert "decreases with M" in r.mechtol and "0.7071" in r.mechtol
    # it holds only with "size" read as the minor semi-axis: explained, not matched
    assert r.status == "explained" and "minor semi-axis" in r.note


def test_damper_fig7_claim_is_reported_false(reports):
    # paper, sec. 3 / fig. 7: "the ellipse ... that minimises RI1 is the smallest" — it is not:
    # closed form, area π/(α√(1-α²)) is smallest at α = 1/√2
    r = row(reports("damper"), "fig. 7: ellipse at the RI1 minimiser")
    assert r.status == "differs" and "0.7071" in r.mechtol


# ---------------------------------------------------------------- 2R (sec. 5.1)
def test_2r_eq11_and_the_optimal_set(reports):
    rep = reports("2r")
    assert row(rep, "eq. 11 closed form").status == "match"
    s = row(rep, "the RI2 minimum is a set")
    assert s.status == "match"
    # paper, sec. 5.1.1 / eq. 12: C_rob radius 6.87 (3 digits); closed form √(189/4)
    radius = row(rep, "radius of C_rob")
    assert radius.status == "match" and radius.value == pytest.approx(np.sqrt(189 / 4), abs=1e-6)
    assert row(rep, "minimum RI2").value == pytest.approx(2.0, abs=1e-9)  # eq. 11: √n, n = 4


def test_2r_dexterous_robust_manipulator(reports):
    # paper, sec. 5.1.1: l1 = 5.61, l2 = 3.97 (3 digits); closed form √31.5 and √15.75
    rep = reports("2r")
    l1, l2 = row(rep, "l1_opt"), row(rep, "l2_opt")
    assert l1.status == l2.status == "match"
    assert l1.value == pytest.approx(np.sqrt(31.5), abs=1e-4)
    assert l2.value == pytest.approx(np.sqrt(15.75), abs=1e-4)


def test_2r_task_based_dexterity(reports):
    # independent computation (docs/derivations/planar2r.py): min over the feasible arc of
    # max_i κ(J_k) at P1..P4 is at l1 = 5.48716, l2 = 4.14018, κ = 3.07951
    r = row(reports("2r"), "task-based dexterity")
    assert "l1 = 5.487" in r.mechtol and "l2 = 4.140" in r.mechtol and "3.0795" in r.mechtol


# ---------------------------------------------------------------- 3R (sec. 5.2)
def test_3r_eq15(reports):
    assert row(reports("3r"), "eq. 15").status == "match"


def test_3r_paper_design_does_not_reach_p3(reports):
    # independent computation (docs/derivations/orth3r_b.py): at z = 2 the paper design
    # reaches radius 7.7544 < √61 = 7.8102; the closest configuration is 0.0528 from P3
    r = row(reports("3r"), "paper design (1.75, 2.5, 3.25, 2.5) reaches")
    assert r.status == "differs" and r.value == pytest.approx(0.0528, abs=1e-4)
    assert "(5, 6, 2)" in r.mechtol


def test_3r_minimiser_is_not_unique_and_reaches_sqrt5(reports):
    rep = reports("3r")
    u = row(rep, "RI2 minimiser is unique")
    # closed form: RI2 = √(n + |Σ cos θ2i|) ≥ √5, reached on the family Σ cos θ2i = 0
    # (info: the paper claims no uniqueness)
    assert u.status == "info" and u.value == pytest.approx(np.sqrt(5), abs=1e-7)
    # paper design over its 4 reachable points: best-posture RI2 = 2.0157334342
    # (independent computation, docs/derivations/orth3r_c.py)
    assert row(rep, "paper design minimises RI2").value == pytest.approx(2.0157334342, abs=1e-8)


def test_3r_printed_box_rows(reports):
    from mechtol.cases.orthogonal3r import PAPER_DESIGN, POINTS
    from mechtol.models import orthogonal_3r_inverse

    rep = reports("3r")
    # closed form: Caro-TB at |cos θ2| = 1 gives Δd2 = C/√6 (4.0825 µm); it rests on an
    # assumption P1 cannot meet, so it is "explained", not "match"
    rec = row(rep, "Caro-TB box at cos θ2 = 1")
    assert rec.value == pytest.approx(10 / np.sqrt(6), abs=1e-6) and rec.status == "explained"
    assert "not physically possible" in rec.note and "-0.6000 or -0.9535" in rec.note
    # closed form: JᵀJ = [[1, 0, c], [0, 1, 0], [c, 0, 1]], V ∝ (1, 0, sign c), c < 0 at P1
    assert row(rep, "Caro-TB sign constraints at P1").value == pytest.approx(-1.0, abs=1e-12)
    # closed form: the worst corner of (4.08, 5.77, 4.08) at P1 is √(Σu² + 2|c| u1 u3)
    c = np.cos(orthogonal_3r_inverse(*PAPER_DESIGN, POINTS[0], index=0)[:, 1])
    worst = np.sqrt(2 * 4.08**2 + 5.77**2 + 2 * np.abs(c).max() * 4.08**2)
    assert row(rep, "the printed box at P1").value == pytest.approx(worst, rel=1e-9)


def test_3r_found_design_is_verified_independently(reports):
    from mechtol.cases.orthogonal3r import POINTS, ri2_all_postures
    from mechtol.models import orthogonal_3r_chain, orthogonal_3r_inverse

    opt = reports("3r").data["opt"]
    for x in opt.optimal_set:
        chain = orthogonal_3r_chain(*x)
        for p in POINTS:
            assert np.allclose(chain.forward(orthogonal_3r_inverse(*x, p)), p, atol=1e-9)
        assert ri2_all_postures(x).min() == pytest.approx(np.sqrt(5), abs=1e-7)


# ---------------------------------------------------------------- PAR2 (Brahmia et al. 2022)
def test_par2_model_rows_carry_mechtol_values(reports):
    rep = reports("par2")
    # closed form (docs/par2.md): eq. 2 minus eq. 3 gives 2x(m1 - m2), so the printed b is 2×
    assert row(rep, "FKM: b").value == pytest.approx(2.0, abs=1e-12)
    assert row(rep, "FKM: a").value == pytest.approx(0.0, abs=1e-12)
    # independent check: eqs 4-5 with the derived coefficients equal the loop closure
    assert row(rep, "eqs 4-5 with the derived coefficients").value < 1e-12
    # regression (mechtol): printed eqs 4-5 complex at 12 of the 13 postures (own angles)
    assert row(rep, "FKM, eqs 4-5 as printed").value == pytest.approx(12 / 13)
    # regression (mechtol): J_q11 as printed is 63 % off central differences; derived: 1e-10
    assert row(rep, "J_q11 of eq. 11").value == pytest.approx(0.6336, abs=1e-3)
    # eq. 18 (real link directions) against FD of the FKM: regression 98 %; at least 50 %
    assert row(rep, "eq. 18 is the sensitivity").value == pytest.approx(0.9817, abs=1e-3)


def test_par2_eigenvalue_rows(reports):
    from mechtol import sensitivity
    from mechtol.cases.par2.tables import symmetric_posture
    from mechtol.models import par2

    rep = reports("par2")
    # closed form: S = J_yᵀJ_y with 8 unit columns has rank 2 and trace 8, so "λ1 … λ7 =
    # 0.5607" (sum 11.364) cannot hold; the value is tr S
    lam = row(rep, "the eigenvalues of S = J_yᵀJ_y")
    assert lam.value == pytest.approx(8.0, abs=1e-12) and lam.status == "differs"
    # the posture was solved for the printed eigenvalues: explained, not match
    fam = row(rep, "eq. 18 (real link directions) has the printed eigenvalues")
    assert fam.status == "explained" and "physically possible" in fam.note
    assert fam.value == pytest.approx(-0.346172, abs=1e-6)  # regression: C_z there (m)
    # independent: eigenvalues of the loop-closure sensitivity (LoopMechanism) at that posture
    J = sensitivity(par2(symmetric_posture())).jacobians[0]
    lam_c = np.linalg.eigvalsh(J @ J.T)
    assert row(rep, "closed-loop eigenvalues").value == pytest.approx(lam_c[0], rel=1e-8)
    assert lam_c == pytest.approx([1.8317, 22.2972], abs=1e-4)  # regression


def test_par2_table2_rows(reports):
    rep = reports("par2")
    # regression (mechtol): Caro-TB on Ŝ at the symmetric posture is 0.1608 µm from Table 2,
    # and no posture of the eigenvalue curve comes closer than 0.1616 µm
    for label in ("without a floor", "with the printed floor"):
        r = row(rep, f"Table 2: paper method on eq. 18 at the symmetric posture, {label}")
        assert r.value == pytest.approx(0.1608, abs=1e-3)
    assert row(rep, "Table 2: Caro-TB on Ŝ along").value == pytest.approx(0.1616, abs=1e-3)
    # the independent Caro-TB of docs/derivations/par2_table2_angles_out.txt at the fitted
    # angles: 1.2518 1.2592 1.4601 1.2518 1.2518 1.2513 1.4601 1.2518 µm
    script = [1.2518, 1.2592, 1.4601, 1.2518, 1.2518, 1.2513, 1.4601, 1.2518]
    assert rep.data["tables"]["fit_box"] == pytest.approx(script, abs=6e-5)
    paper = np.array([1.2507, 1.2606, 1.4611, 1.2535, 1.2549, 1.2426, 1.4611, 1.2563])
    fit = row(rep, "Table 2: Caro-TB on Ŝ at the recovered angles")
    assert fit.value == pytest.approx(np.abs(np.array(script) - paper).max(), abs=1e-4)
    assert fit.status == "explained" and "not physically possible" in fit.note
    # Table 2 (as printed): its ±x entries spread 1.2563 - 1.2507 = 0.0056 µm
    assert row(rep, "Table 2 gives D1, d1, D2, d2").value == pytest.approx(0.0056, abs=1e-9)
    # sec. 4.1: ΔLb* = K1 ΔLb = 0.7 × 1.4611 = 1.0228 µm (eq. 14): the paper's own arithmetic
    assert row(rep, "ΔLb* = K1 ΔLb").value == pytest.approx(0.7 * 1.4611, abs=1e-12)
    assert row(rep, "ΔLb* = K1 ΔLb").status == "info"


def test_par2_closed_loop_tables_at_the_symmetric_posture(reports):
    from mechtol import synthesize_tolerances
    from mechtol.cases.par2.tables import symmetric_posture
    from mechtol.models import par2

    rep = reports("par2")
    # independent: Caro-TB on Ŝ (floor 0.1021) on the loop-closure Jacobian there; Brahmia-TB
    # with K1 = 0.7 needs 0.7 ΔLb ≥ 0.5 µm, and 0.7 ΔLb is below it
    box = synthesize_tolerances(
        par2(symmetric_posture()), 10e-6, method="caro-modified", options={"floor": 0.1021},
        minimum=0.5e-6,
    )  # fmt: skip
    lb = row(rep, "Table 3, Lb1, Lb2 reduced (Brahmia-TB) under the closed-loop")
    assert lb.value == pytest.approx(0.7 * box.tolerances[2] * 1e6, rel=1e-6) and lb.value < 0.5
    t2 = np.array([1.2507, 1.2606, 1.4611, 1.2535, 1.2549, 1.2426, 1.4611, 1.2563])
    r = row(rep, "Table 2 (Caro-TB on Ŝ) under the closed-loop model")
    assert r.value == pytest.approx(np.abs(box.tolerances * 1e6 - t2).max(), rel=1e-6)


def test_par2_floor_over_the_workspace(reports):
    from mechtol.models import par2_workspace
    from mechtol.models.par2 import par2_closed_loop_jacobian

    rep = reports("par2")
    # independent: every one of the 256 corners of the 0.5 µm box at every cell of the eq. 7
    # workspace (n = 160), with the closed-loop Jacobian (tested against the loop closure)
    ws = par2_workspace(0.44, 0.4, 0.6, n=160)
    J = par2_closed_loop_jacobian(ws.q, np.array([0.275, 0.4, 0.6, 0.055] * 2))
    S = np.array(np.meshgrid(*[[-1.0, 1.0]] * 8)).reshape(8, -1)
    err = np.linalg.norm(J @ S, axis=1).max(axis=1) * 0.5  # µm
    no_filter = row(rep, "the 0.5 µm floor alone meets 10 µm over the eq. 7 workspace, without")
    with_filter = row(rep, "the 0.5 µm floor alone meets 10 µm over the eq. 7 workspace, where")
    assert no_filter.value == pytest.approx(err.max(), rel=1e-9)
    assert with_filter.value == pytest.approx(err[ws.kappa <= 5].max(), rel=1e-9)
    assert no_filter.value > 10 > with_filter.value  # regression: 12.262 and 9.629 µm


def test_par2_published_boxes_break_10_um_under_the_closed_loop(reports):
    rep = reports("par2")
    # regression (mechtol, docs/par2.md): worst full-model error on the 328 grid postures
    published = (
        ("Table 2 box (Caro-TB, modified)", 23.398),
        ("Table 3 box (Lb1", 22.972),
        ("Table 3 box (D1", 23.419),
        ("paper method on eq. 18", 23.106),
    )
    for name, worst in published:
        assert row(rep, name).value == pytest.approx(worst, abs=2e-3)
    exact = rep.data["comparison"][0].box
    assert exact.status == "optimal" and exact.worst_error == pytest.approx(1.0, abs=1e-6)
    dense = rep.data["exact_dense"]
    assert dense.status == "optimal" and dense.worst_error == pytest.approx(1.0, abs=1e-6)
    assert len(rep.data["dense"].poses) == 328


def test_par2_workspace_and_table1_rows(reports):
    rep = reports("par2")
    # closed form of the 'no-offset' reading: (π/6)·2·La·Lb·(cos π/6 - cos 11π/12)
    r = row(rep, "S_w of eqs 6-8 at Table 1's dimensions, reading 'no-offset'")
    assert r.value == pytest.approx(0.48 * np.pi / 6 * (np.cos(np.pi / 6) + np.cos(np.pi / 12)))
    front = rep.data["design"]["front"]
    ok = np.isfinite(front.objectives)
    assert ok.sum() >= 5 and np.all(np.diff(front.objectives[ok]) >= -1e-9)  # a Pareto front
    assert np.all(front.constraints[ok] <= front.epsilons[ok] + 1e-12)
    # Table 1's S_w = 0.7477 m²: the numerical area is 0.2121 m² (regression, docs/par2.md)
    assert row(rep, "S_w swept by C").value == pytest.approx(0.2121, abs=1e-4)


def test_par2_dc_mean_rows(reports):
    rep = reports("par2")
    # Table 3: ΔC_mean 3.729385284 → 4.105031894 µm is +10.07 %; → 3.209646693 is -13.936 %
    d = row(rep, "ΔC_mean change, D1 and D2 reduced (printed")
    assert d.value == pytest.approx((4.105031894 / 3.729385284 - 1) * 100, rel=1e-12)
    lb = row(rep, "ΔC_mean change, Lb1 and Lb2 reduced (printed")
    assert lb.value == pytest.approx((3.209646693 / 3.729385284 - 1) * 100, rel=1e-12)
    # regression (mechtol): at its 13 postures only the direction of the change agrees
    for model, lb_pct, d_pct in (("eq. 18", -1.035, 2.613), ("closed loop", -6.035, 2.211)):
        a = row(rep, f"ΔC_mean change at the 13 postures ({model}), Lb1")
        b = row(rep, f"ΔC_mean change at the 13 postures ({model}), D1")
        assert a.value == pytest.approx(lb_pct, abs=2e-3)
        assert b.value == pytest.approx(d_pct, abs=2e-3)


# ------------------------------------------------ every case (last: the reports are cached)
def test_every_row_has_a_status_of_the_vocabulary_and_its_reason(reports):
    from mechtol.reproduction import STATUSES

    # property (docs/reproduction.md): "explained" names its assumption and whether it is
    # physically possible; "differs" gives its reason
    for name in CASES:
        for r in reports(name).rows:
            assert r.status in STATUSES
            if r.status == "explained":
                assert r.note.startswith("under ") and "physically possible" in r.note, r
            if r.status == "differs":
                assert r.note, r


def test_3r_p1_is_the_most_restrictive_pose_at_its_second_ik_solution(reports):
    """Sec. 5.2: P1 is most restrictive exactly when it takes its second inverse-kinematics
    solution (cos θ2 = −0.9535, a posture the arm can take): explained, not differs."""
    r = row(reports("3r"), "most restrictive ellipsoid")
    assert r.status == "explained" and "cos θ2 = -0.9535" in r.note
    assert "physically possible" in r.note and "not physically" not in r.note


def test_a_value_below_the_papers_digits_is_printed_in_significant_digits():
    """PAR2's eq. 26 gives λ̂ = C²/(K2‖Ŷ‖²) = 2.78e-9, not the printed 0.1021: the row says
    2.78e-09, not 0.0000000."""
    from mechtol.reproduction import compare_number

    r = compare_number("λ̂", "0.1021", 2.78e-9)
    assert r.mechtol == "2.78e-09" and r.status == "differs"
    assert compare_number("x", "0.1021", 0.0).mechtol == "0.0000000"


def test_par2_rows_computed_from_the_papers_own_numbers_are_info(reports):
    """Issue 29: Table 3's percentage columns and the ΔC_mean changes of the printed values
    are the paper's own arithmetic (one verdict for one truncation: info, with its note)."""
    rep = reports("par2")
    for q in ("Table 3's percentage columns", "ΔC_mean change, Lb1 and Lb2 reduced (printed",
              "ΔC_mean change, D1 and D2 reduced (printed"):  # fmt: skip
        assert row(rep, q).status == "info", q
    assert "truncates" in row(rep, "ΔC_mean change, Lb1 and Lb2 reduced (printed").note
    assert row(rep, "ΔC_mean change, Lb1").value == pytest.approx(
        (3.209646693 / 3.729385284 - 1) * 100, rel=1e-9)  # Table 3 as printed  # fmt: skip


def test_zhu_tb_includes_rejects_on_both_arms_of_the_paper(reports):
    """Caro et al. 2005, sec. 4 (cf. Fig. 8): Zhu-TB includes some rejects — on the 2R and,
    run without the minima it does not have, on the 3R. The worst corner error / C of each
    box is recomputed here: the 2R from its closed-form Jacobian, the 3R from eq. 15."""
    import itertools

    from mechtol.cases import orthogonal3r as c3
    from mechtol.cases import planar2r as c2

    def worst(J, d):  # the largest corner error over the poses, every sign pattern
        signs = np.array(list(itertools.product([-1.0, 1.0], repeat=len(d))))
        return max(np.linalg.norm(signs * d @ Jk.T, axis=1).max() for Jk in J)

    found = {}
    for case, name in ((c2, "2r"), (c3, "3r")):
        report = reports(name)
        claim = row(report, "Zhu-TB includes some rejects")
        zhu = next(r for r in report.data["comparison"] if r.method == "zhu")
        assert claim.status == "match" and zhu.rejects and zhu.box is not None
        q = report.data["arm"].poses.values
        if case is c2:
            t1, t12 = q[:, 0], q[:, 0] + q[:, 1]
            J = np.stack([np.stack([np.cos(t1), np.cos(t12)], 1),
                          np.stack([np.sin(t1), np.sin(t12)], 1)], 1)  # fmt: skip
        else:
            J = c3.eq15(q[:, 0], q[:, 1])
        found[case] = worst(J, zhu.tolerances) / c3.ACCURACY
        assert found[case] == pytest.approx(claim.value, rel=1e-6) and found[case] > 1.3


def test_table_2_box_at_the_symmetric_critical_posture_against_the_circle_model(reports):
    """Table 2's box under the physical model at the posture it was designed for, the
    symmetric one (q = (5.8140, 3.6108) rad): every corner of the box through the two-circle
    forward model (no Newton), its worst error is the row's value — 17.38 µm, an independent
    audit's figure, not the 10 µm the paper designs for."""
    import itertools

    from mechtol.cases.par2 import tables
    from mechtol.cases.par2.constants import TABLE2_M, Y
    from mechtol.models import par2_circle_fkm

    q = tables.symmetric_posture()
    assert np.allclose(q, [[5.8140, 3.6108]], atol=5e-5)
    x0 = par2_circle_fkm(q, Y)[0]
    worst = max(np.linalg.norm(par2_circle_fkm(q, Y + np.array(s) * TABLE2_M)[0] - x0)
                for s in itertools.product([-1.0, 1.0], repeat=8))  # fmt: skip
    found = row(reports("par2"), "Table 2 box: error ≤ 10 µm at the symmetric")
    assert found.status == "differs" and found.value == pytest.approx(worst * 1e6, rel=1e-6)
    assert round(worst * 1e6, 2) == 17.38 and np.allclose(x0, [0.0, -0.3462], atol=5e-5)


def test_the_fitted_angles_give_table_2s_magnitudes_not_its_signs_nor_a_posture(reports):
    """Eq. 18 written here from its printed form at the fitted (q1, q2, ψ1, ψ2): the worst
    corner's signs, sign(V), are (−,−,−,+,+,−,−,−), not Table 2's (−,−,+,+,+,+,−,−); and
    the note says why no posture has those columns (the loop closes nowhere with both)."""
    from mechtol.cases.par2.tables import FIT_ANGLES

    q1, q2, p1, p2 = FIT_ANGLES
    J = np.array([[1, np.cos(q1), -np.cos(p1), -1, -1, -np.cos(q2), np.cos(p2), 1],
                  [0, -np.sin(q1), -np.sin(p1), 0, 0, -np.sin(q2), -np.sin(p2), 0]])  # fmt: skip
    v = np.linalg.svd(J)[2][0]
    v = v * np.sign(v[0]) * -1  # Table 2 starts with −
    signs = "(" + ",".join("+" if x > 0 else "−" for x in v) + ")"
    found = row(reports("par2"), "Table 2's signs, sign(V), at the recovered angles")
    assert found.mechtol == signs == "(−,−,−,+,+,−,−,−)" and found.status == "differs"
    fit = row(reports("par2"), "Table 2: Caro-TB on Ŝ at the recovered angles")
    assert "no posture has its columns" in fit.note and "not at (351.9°, 178.3°)" in fit.note


def test_the_printed_boxes_under_eq_18_at_the_symmetric_posture(reports):
    """Eq. 18 written here from the link directions of the symmetric posture (its printed
    form, no model of mechtol's): the worst corner of each printed box, against sec. 4's
    "always less than or equal to 10 µm" — Table 2 10.057 µm, Table 3 Lb reduced 9.939 µm,
    D reduced 10.055 µm."""
    import itertools

    from mechtol.cases.par2 import tables
    from mechtol.cases.par2.constants import TABLE2_SIGNED, TABLE3_D, TABLE3_LB, Y
    from mechtol.models.par2 import par2_circle_fkm

    q = tables.symmetric_posture()[0]
    c = par2_circle_fkm(q[None], Y)[0]  # C, from the two circles
    ex = np.array([1.0, 0.0])
    u1, u2 = np.array([np.cos(q[0]), np.sin(q[0])]), np.array([np.cos(q[1]), np.sin(q[1])])
    a1, a2 = Y[0] * ex + Y[1] * u1, -Y[4] * ex + Y[5] * u2  # the elbows (motors at ±D_i)
    b1, b2 = c + Y[3] * ex, c - Y[7] * ex  # the platform joints
    v1, v2 = (b1 - a1) / np.linalg.norm(b1 - a1), (b2 - a2) / np.linalg.norm(b2 - a2)
    # eq. 17-18 as the paper builds it: each branch's unit columns (D, La, Lb, d)
    J = np.column_stack([ex, u1, v1, -ex, -ex, u2, v2, ex])
    corners = np.array(list(itertools.product([-1.0, 1.0], repeat=8)))
    for label, box, want in (("Table 2 box", np.abs(TABLE2_SIGNED), 10.057),
                             ("Table 3 box, Lb1, Lb2 reduced", TABLE3_LB, 9.939),
                             ("Table 3 box, D1, D2 reduced", TABLE3_D, 10.055)):  # fmt: skip
        worst = np.linalg.norm((corners * box) @ J.T, axis=1).max()
        found = row(reports("par2"), f"{label}: error ≤ 10 µm under eq. 18 at the symmetric")
        assert round(worst, 3) == want and found.value == pytest.approx(worst, rel=1e-9)
        assert found.status == ("match" if worst <= 10 else "differs")


def test_the_printed_arithmetic_of_par2_is_info_with_its_figures(reports):
    """Statements that are arithmetic on the paper's own numbers are rows, `info` (never
    `match`): D_i, d_i against Table 1; Y_r²; the K1 range; 6 of 8 wider, volume 0.862."""
    from mechtol.cases.par2.constants import TABLE3_FIRST, TABLE3_LB

    rep = reports("par2")
    for start in ("nominal D_i = 0.275 m", "Y_r² = (0.01)²", "0.7 ≤ K1 ≤ 0.9",
                  "wider tolerances for 6 of the 8"):  # fmt: skip
        assert row(rep, start).status == "info"
    wide = row(rep, "wider tolerances for 6 of the 8")
    assert int(np.sum(TABLE3_LB > TABLE3_FIRST)) == 6
    assert wide.value == pytest.approx(np.prod(TABLE3_LB / TABLE3_FIRST), rel=1e-12)
    assert wide.value < 1  # the box is smaller although six tolerances are wider


def test_eq_11s_isocontours_are_the_printed_ellipses(reports):
    """Sec. 5.1.1: on ε1 (a1 = 1/r, b1 = 1/√(2n − r²)) and ε2 (axes exchanged), in axes
    turned by 45°, eq. 11 written here gives RI2 = r — where every target is reachable; the
    row checks the same through the stacked Jacobian."""
    from mechtol.cases.planar2r import TARGETS

    n, c = len(TARGETS), float(np.sum(TARGETS**2))
    t = np.linspace(0.05, np.pi / 2 - 0.05, 50)
    for r in (2.2, 2.5):
        for a, b in ((1 / r, 1 / np.sqrt(2 * n - r**2)), (1 / np.sqrt(2 * n - r**2), 1 / r)):
            L1, L2 = a * np.sqrt(c) * np.cos(t), b * np.sqrt(c) * np.sin(t)
            l1, l2 = (L1 - L2) / np.sqrt(2), (L1 + L2) / np.sqrt(2)
            k = (l1 > 0) & (l2 > 0)
            cos2 = (np.sum(TARGETS**2, 1)[None] - (l1[k]**2 + l2[k]**2)[:, None]) / (
                2 * l1[k] * l2[k])[:, None]  # fmt: skip
            assert np.allclose(np.sqrt(n + np.abs(cos2.sum(1))), r, rtol=0, atol=1e-12)
    found = row(reports("2r"), "eq. 11: RI2 isocontours are the ellipses")
    assert found.status == "match" and found.value < 1e-9


def test_the_printed_sign_of_u2_is_a_free_choice_under_the_recovered_assumption(reports):
    """Sec. 5.2's u2 = −5.77: at cos θ2 = 1 the 3R Jacobian (eq. 15: columns (1, 0, 0),
    (0, 1, 0), (1, 0, 0) written here) has V2 = 0 and a worst error even in u2."""
    J = np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]])
    v = np.linalg.svd(J)[2][0]
    u = np.array([4.08, 5.77, 4.08])
    assert abs(v[1]) < 1e-15
    assert np.linalg.norm(J @ u) == pytest.approx(np.linalg.norm(J @ (u * [1, -1, 1])))
    found = row(reports("3r"), "the printed sign of u2 = −5.77")
    assert found.status == "explained" and found.value == pytest.approx(0.0, abs=1e-12)


def test_eq_11s_jq22_and_jx_are_the_derivatives_of_eqs_2_and_3(reports):
    """J_q22 and J_x as printed in eq. 11 are the derivatives of ½ eqs 2-3 (J_q11's typo
    apart): at one posture, C from the two-circle model, the angles of the FKM section, the
    derivatives taken here with complex steps."""
    from mechtol.cases.par2.constants import Y
    from mechtol.models import par2_circle_fkm, par2_fkm_angles

    D, d, La, Lb = 2 * Y[0], 2 * Y[3], Y[1], Y[2]
    q = np.array([[5.6, 3.8]])
    x, z = par2_circle_fkm(q, Y)[0]
    q2 = par2_fkm_angles(q)[0, 1]
    k = (D - d) / 2

    def g2(t, xx=x, zz=z):  # ½ eq. 3: x_A2 = -D/2 - La cos q2, z_A2 = -La sin q2, x_B2 = x - d/2
        return 0.5 * ((xx + k + La * np.cos(t)) ** 2 + (zz + La * np.sin(t)) ** 2 - Lb**2)

    h = 1e-20
    jq22 = -(x + k + La * np.cos(q2)) * La * np.sin(q2) + (z + La * np.sin(q2)) * La * np.cos(q2)
    assert jq22 == pytest.approx(g2(q2 + 1j * h).imag / h, rel=1e-12)
    assert x + k + La * np.cos(q2) == pytest.approx(g2(q2, x + 1j * h).imag / h, rel=1e-12)
    for name in ("J_q22 of eq. 11", "J_x of eq. 11"):
        found = row(reports("par2"), name)
        assert found.status == "match" and found.value < 1e-6


def test_type_3_is_out_of_reach_because_no_arm_meets_its_forearm_in_the_ranges(reports):
    """Sec. 2.5's Type 3 (J_q and J_x singular together) needs a Type 1 posture, an arm
    parallel to its forearm: the closest, searched here on a finer grid with the two-circle
    model's points, keeps a sine of 0.18 or more."""
    from mechtol.cases.par2.constants import Y
    from mechtol.models import PAR2_JOINT_RANGES, par2_circle_fkm

    (a1, b1), (a2, b2) = PAR2_JOINT_RANGES
    g = np.meshgrid(np.linspace(a1, b1, 601), np.linspace(a2, b2, 601), indexing="ij")
    q = np.column_stack([g[0].ravel(), g[1].ravel()])
    c = par2_circle_fkm(q, Y)
    ok = np.isfinite(c).all(axis=1)
    q, c = q[ok], c[ok]
    low = np.inf
    for i, sx in ((0, 1.0), (1, -1.0)):  # motors at ±D_i, platform joints at C ± d_i
        u = np.column_stack([np.cos(q[:, i]), np.sin(q[:, i])])
        a = np.column_stack([sx * Y[4 * i] + Y[4 * i + 1] * u[:, 0], Y[4 * i + 1] * u[:, 1]])
        v = c + np.array([sx * Y[4 * i + 3], 0.0]) - a
        low = min(low, np.min(np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
                              / np.linalg.norm(v, axis=1)))  # fmt: skip
    found = row(reports("par2"), "Type 3 singularity (J_q and J_x singular together)")
    assert low > 0.18 and found.status == "match"


def test_eq_18_clashes_with_eq_16_in_branch_2s_x_entries(reports):
    """Eq. 16's u2 = cos q2 x − sin q2 z and v2 = −cos ψ2 x − sin ψ2 z against eq. 18's printed
    columns (−cos q2, −sin q2) and (cos ψ2, −sin ψ2), both written here: only those two x
    entries differ."""
    q2, p2 = 0.7, 2.1
    eq16 = {"La2": (np.cos(q2), -np.sin(q2)), "Lb2": (-np.cos(p2), -np.sin(p2))}
    eq18 = {"La2": (-np.cos(q2), -np.sin(q2)), "Lb2": (np.cos(p2), -np.sin(p2))}
    for name in ("La2", "Lb2"):
        assert eq16[name][0] == -eq18[name][0] and eq16[name][1] == eq18[name][1]
    found = row(reports("par2"), "eq. 18's columns are eq. 16's unit vectors")
    assert found.status == "differs" and found.value == 2
    assert "x of La2, x of Lb2" in found.mechtol


def test_the_three_sets_of_sec_3_bounds_and_table_1(reports):
    rep = reports("par2")
    # sec. 3 prints (D - d, La, Lb) bounds three times (m): the multi-objective problem,
    # the ε vector [5 -19π/12 2π -17π/12 π -0.07 0.18 -0.20 0.45 -0.20 0.45] and the
    # single-objective problem; Table 1 gives 0.440, 0.400, 0.600 m
    printed = {
        "multi-objective problem": ((0.07, 0.18), (0.20, 0.6), (0.20, 1.0)),
        "ε vector": ((0.07, 0.18), (0.20, 0.45), (0.20, 0.45)),
        "single-objective problem": ((0.20, 0.70), (0.20, 0.60), (0.20, 1.00)),
    }
    table1 = (0.440, 0.400, 0.600)
    for label, box in printed.items():
        inside = all(lo <= v <= hi for v, (lo, hi) in zip(table1, box))
        r = row(rep, f"Table 1's design inside the bounds of the {label}")
        assert r.status == ("match" if inside else "differs"), label
        for crit in ("numerical S_w", "eq. 6 S_w ('extremes')"):
            d = rep.data["design"]["designs"][(label, crit)]
            assert all(lo - 1e-9 <= v <= hi + 1e-9 for v, (lo, hi) in zip(d.x, box))
    assert row(rep, "Table 1's design inside the bounds of the single-objective").status == "match"
