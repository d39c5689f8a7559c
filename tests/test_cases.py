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
    cd = row(rep, "C_d at M/M_max = 1/2")
    assert cd.status == "match" and cd.value == pytest.approx(13.78, abs=5e-3)
    # closed form: Cd = F0/(ω X0) √(1 - α²) at α = 1/2
    assert cd.value == pytest.approx(10 / (2 * np.pi * 0.1) * np.sqrt(0.75), rel=1e-6)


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
    assert u.status == "differs" and u.value == pytest.approx(np.sqrt(5), abs=1e-7)
    # paper design over its 4 reachable points: best-posture RI2 = 2.0157334342
    # (independent computation, docs/derivations/orth3r_c.py)
    assert row(rep, "paper design minimises RI2").value == pytest.approx(2.0157334342, abs=1e-8)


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
def test_par2_rows_state_the_corrections_and_the_published_boxes(reports):
    rep = reports("par2")
    assert row(rep, "FKM, eqs 4-5 as printed").status == "differs"
    assert row(rep, "eq. 18 is the sensitivity").status == "differs"
    # sec. 4: 0.5607 + 7.4393 = 8 = trace of J_yᵀJ_y (closed form: eq. 18 has unit columns)
    assert row(rep, "eigenvalues of J_yᵀJ_y").status == "match"
    for name in ("Table 2 box", "Table 3 box (Lb1", "Table 3 box (D1", "paper method on eq. 18"):
        r = row(rep, name)
        # designed on eq. 18, they break 10 µm under the physical model (docs/par2.md)
        assert r.status == "differs" and "µm full model" in r.mechtol
    exact = rep.data["comparison"][0].box
    assert exact.status == "optimal" and exact.worst_error == pytest.approx(1.0, abs=1e-6)
    dense = rep.data["exact_dense"]
    assert dense.status == "optimal" and dense.worst_error == pytest.approx(1.0, abs=1e-6)
    assert len(rep.data["dense"].poses) > 300


def test_par2_workspace_and_table1_rows(reports):
    rep = reports("par2")
    # Table 1: S_w = 0.7477 m²; no reading of eqs 6-8 nor the numerical area gives it
    for r in rep.rows:
        if r.quantity.startswith(("S_w of eqs 6-8", "S_w swept", "ε-constraint optimum")):
            assert r.status == "differs" and r.note
    # closed form of the 'no-offset' reading: (π/6)·2·La·Lb·(cos π/6 - cos 11π/12)
    r = row(rep, "S_w of eqs 6-8 at Table 1's dimensions, reading 'no-offset'")
    assert r.value == pytest.approx(0.48 * np.pi / 6 * (np.cos(np.pi / 6) + np.cos(np.pi / 12)))
    front = rep.data["design"]["front"]
    ok = np.isfinite(front.objectives)
    assert ok.sum() >= 5 and np.all(np.diff(front.objectives[ok]) >= -1e-9)  # a Pareto front
    assert np.all(front.constraints[ok] <= front.epsilons[ok] + 1e-12)


def test_par2_tables_2_and_3_rows(reports):
    rep = reports("par2")
    # sec. 4.1: ΔLb* = K1 ΔLb = 0.7 × 1.4611 = 1.0228 µm (eq. 14)
    assert row(rep, "ΔLb* = K1 ΔLb").status == "match"
    assert row(rep, "Table 3's percentage columns").status == "match"
    # Table 3: ΔC_mean 3.729385284 → 4.105031894 µm is +10.07 %
    assert row(rep, "ΔC_mean change, D1 and D2 reduced").status == "match"
    # at the recovered angles Caro-TB on Ŝ has the printed eigenvalues and is within 0.01 µm
    fit = row(rep, "Table 2: Caro-TB on Ŝ at the recovered angles")
    assert "0.5607, 7.4393" in fit.note
    paper = np.array([1.2507, 1.2606, 1.4611, 1.2535, 1.2549, 1.2426, 1.4611, 1.2563])
    assert np.abs(rep.data["tables"]["fit_box"] - paper).max() < 0.01
    # the independent Caro-TB of docs/derivations/par2_table2_angles_out.txt
    script = [1.2518, 1.2592, 1.4601, 1.2518, 1.2518, 1.2513, 1.4601, 1.2518]
    assert rep.data["tables"]["fit_box"] == pytest.approx(script, abs=6e-5)
    # the physical postures with the printed eigenvalues stay ≥ 0.19 µm away (docs/par2.md)
    assert row(rep, "Table 2: Caro-TB on Ŝ at a posture").status == "differs"
