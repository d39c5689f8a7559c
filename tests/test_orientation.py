"""Separate position and orientation requirements (issue 11, point 5): two Euclidean bounds
at every pose, two cone families in the exact method, validated and reported."""

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from mechtol import ToleranceProblem, synthesize_tolerances, validate_box, worst_case
from mechtol.cli import main
from mechtol.errors import InputError
from mechtol.study import load_study
from mechtol.study.spec import SpecError
from mechtol.study.workflow import read_tolerances, synthesize
from mechtol.tolerancing.accuracy import Accuracy
from mechtol.tolerancing.corners import all_corners

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
POSE = EXAMPLES / "puma560_pose.toml"
ARCSEC = np.pi / 648000


def brute_blocks(J, d, cp, co):
    """Independent worst case: every corner, position rows 0-2 and rotation rows 3-5 apart."""
    E = np.einsum("knl,ml->kmn", J, all_corners(J.shape[2]) * d)
    return (np.linalg.norm(E[..., :3], axis=-1).max(axis=1) / cp,
            np.linalg.norm(E[..., 3:], axis=-1).max(axis=1) / co)  # fmt: skip


def slsqp_optimum(J, cp, co):
    """Independent optimum: SLSQP on Δ over every corner of both blocks at every pose."""
    from scipy.optimize import minimize

    l = J.shape[2]
    S = all_corners(l)
    R = np.concatenate([np.concatenate([J[q][None, :3] / cp, J[q][None, 3:] / co]) for q in
                        range(len(J))])  # fmt: skip
    R = np.concatenate([r[None] * S[:, None, :] for r in R])  # (m, 3, l)
    scale = np.linalg.norm(R, axis=1).max(axis=0)
    R = R / scale
    cons = {"type": "ineq", "fun": lambda y: 1.0 - np.sum((R @ y) ** 2, axis=1),
            "jac": lambda y: -2.0 * np.einsum("mn,mnl->ml", R @ y, R)}  # fmt: skip
    res = minimize(lambda y: -np.sum(np.log(y)), np.full(l, 0.5 / l), jac=lambda y: -1.0 / y,
                   bounds=[(1e-12, None)] * l, constraints=[cons], method="SLSQP",
                   options={"ftol": 1e-14, "maxiter": 2000})  # fmt: skip
    return float(-res.fun - np.sum(np.log(scale)))


def test_split_norms_are_each_blocks_share_of_its_own_bound():
    acc = Accuracy.split(50e-6, 20 * ARCSEC)
    E = np.array([[30e-6, 40e-6, 0, 0, 0, 0], [0, 0, 10e-6, 12 * ARCSEC, 0, 16 * ARCSEC]])
    assert acc.norms(E) == pytest.approx([1.0, 1.0])  # 50 µm; 20 arcsec (3-4-5 triangles)
    assert acc.block_norms(E) == pytest.approx(np.array([[1.0, 0.0], [0.2, 1.0]]))
    assert acc.describe().startswith("position ≤ 5e-05, orientation ≤ 9.69")
    with pytest.raises(InputError, match="cover"):
        ToleranceProblem.of(np.ones((2, 4, 3)), acc)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    arrays(float, st.tuples(st.integers(1, 4), st.just(6), st.integers(2, 5)),
           elements=st.floats(-1, 1)).filter(lambda J: np.linalg.norm(J, axis=1).min() > 0.05),
    st.floats(0.2, 5.0),
)  # fmt: skip
def test_exact_box_meets_both_bounds_binds_and_is_the_global_optimum(J, co):
    """Property: the exact box meets both bounds at every corner of every pose (brute force),
    one of them binds, and its log-volume is an independent all-corner SLSQP optimum."""
    acc = Accuracy.split(1.0, co)
    box = synthesize_tolerances(J, acc)
    p, o = brute_blocks(J, box.tolerances, 1.0, co)
    assert max(p.max(), o.max()) <= 1 + 1e-9
    assert max(p.max(), o.max()) >= 1 - 1e-6
    assert box.status == "optimal"
    assert np.sum(np.log(box.tolerances)) == pytest.approx(slsqp_optimum(J, 1.0, co), abs=1e-5)
    wc = worst_case(J, box, acc)
    assert wc.block_errors == pytest.approx(np.column_stack([p, o]), rel=1e-9, abs=1e-12)


def test_ellipsoid_methods_refuse_separate_bounds_and_sufficient_honours_both():
    J = np.random.default_rng(3).normal(size=(5, 6, 4))
    acc = Accuracy.split(1.0, 0.5)
    with pytest.raises(InputError, match="separate position and orientation"):
        synthesize_tolerances(J, acc, method="caro-modified")
    box = synthesize_tolerances(J, acc, method="sufficient")
    p, o = brute_blocks(J, box.tolerances, 1.0, 0.5)
    assert max(p.max(), o.max()) <= 1 + 1e-9


@pytest.fixture(scope="module")
def pose_study():
    study = load_study(POSE)
    return study, synthesize(study)


def test_the_puma_example_certifies_every_dh_parameter_against_both_bounds(pose_study):
    """All 24 DH parameters of the PUMA 560 (no refusal), and an independent full-model check
    of the issued table: tool point and rotation angle (arccos((tr R R0ᵀ - 1)/2)) at each
    pose's reported worst corner within 50 µm and 20 arcsec."""
    study, r = pose_study
    assert len(study.variables) == 24 and r.box.status == "optimal"
    v = r.validation
    assert v.passed and v.nonlinear_blocks.shape == (len(study.mechanism.poses), 2)
    chain, vmap, Q = study.chain, study.mechanism.variables_map, study.mechanism.poses.values
    x0 = np.array([x.nominal for x in study.mechanism.variables])
    p0, R0 = chain.pose(Q)
    for b in range(2):
        worst = []
        for k in np.argsort(-v.nonlinear_blocks[:, b])[:5]:
            dx = r.tolerances * v.nonlinear_corners[k]
            p, R = chain.pose(Q[k : k + 1], dict(zip(vmap.values(), x0 + dx)))
            angle = np.arccos(np.clip((np.trace(R[0] @ R0[k].T) - 1) / 2, -1, 1))
            worst.append(np.linalg.norm(p[0] - p0[k]) if b == 0 else angle)
        assert max(worst) <= (50e-6, 20 * ARCSEC)[b] * (1 + 1e-9)
    both = v.linear.block_errors.max(axis=0)
    assert both.max() == pytest.approx(v.linear.worst) and both.min() > 0.9  # both matter


def test_validate_reports_both_requirements_and_fails_on_the_orientation_alone(
    pose_study, tmp_path, capsys
):
    study, r = pose_study
    out = tmp_path / "table.toml"
    assert main(["synthesize", str(POSE), "--output", str(out), "--quiet"]) == 0
    capsys.readouterr()
    assert main(["validate", str(POSE), "--tolerances", str(out), "--samples", "200",
                 "--json"]) == 0  # fmt: skip
    doc = json.loads(capsys.readouterr().out)
    assert doc["position"]["worst_linear"] <= 50e-6 and doc["orientation"]["unit"] == "rad"
    assert doc["orientation"]["worst_nonlinear"] <= 20 * ARCSEC * (1 + 1e-9)
    # joint zeros 3x wider: the rotation fails while the tool point may still pass
    table = read_tolerances(study, out)
    wide = np.where([n.startswith("theta") for n in study.variables], 3 * table, table)
    v = validate_box(r.problem, wide)
    assert not v.passed and v.nonlinear_blocks[:, 1].max() > 1


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ('orientation_bound = 20', "has no unit"),
        ('orientation_bound = "20 um"', "orientation_bound"),
        ('orientation_bound = "20 arcsec"\norientation_length = "0.1 m"', "cannot be combined"),
    ],
)
def test_bad_orientation_bounds_are_refused_with_their_line(tmp_path, line, message):
    text = POSE.read_text().replace('orientation_bound = "20 arcsec"', line)
    path = tmp_path / "s.toml"
    path.write_text(text)
    with pytest.raises(SpecError, match=message) as e:
        load_study(path)
    assert str(e.value).startswith(f"{path}:")


def test_an_ellipsoid_method_is_refused_in_study_file_terms(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(POSE.read_text().replace('method = "exact"', 'method = "caro"'))
    with pytest.raises(SpecError, match=r"accuracy\.orientation_bound"):
        synthesize(load_study(path))


def test_review_findings_stay_fixed(tmp_path, capsys):
    """An adversarial review's findings: rounding steps down the failing requirement's
    tolerances; an orientation bound needs rotation rows in rad; an infeasible minimum names
    the bound that fails; each requirement's worst is reported at its own pose."""
    from mechtol.errors import InputError
    from mechtol.kinematics.mechanism import ChainMechanism
    from mechtol.kinematics.robots import robot
    from mechtol.model import Poses
    from mechtol.tolerancing.box import InfeasibleToleranceError

    big = tmp_path / "big.toml"
    text = POSE.read_text().replace('bound = "50 um"', 'bound = "5 mm"')
    big.write_text(text.replace('"20 arcsec"', '"1 deg"').replace("count = 100", "count = 40"))
    r = synthesize(load_study(big))
    assert r.validation.passed and len(r.issued.stepped_down) < 60  # was 480, then REJECTS
    arm = robot("puma560")
    mech = ChainMechanism(arm, {"a2": "a2", "d4": "d4"}, Poses(np.zeros((2, 6))),
                          orientation_scale=0.1)  # fmt: skip
    with pytest.raises(InputError, match="orientation_scale=1"):
        ToleranceProblem.of(mech, Accuracy.split(50e-6, 1e-4))
    J = np.zeros((1, 6, 2))
    J[0, 0, 0] = J[0, 4, 1] = 1.0  # x1 moves the point, x2 turns the tool
    with pytest.raises(InfeasibleToleranceError, match=r"orientation accuracy bound C = 0\.0001"):
        synthesize_tolerances(J, Accuracy.split(1e-3, 1e-4), minimum=[1e-6, 1e-3])
    assert main(["synthesize", str(POSE), "--json", "--quiet"]) == 0
    doc = json.loads(capsys.readouterr().out)
    for block in ("position", "orientation"):
        per_pose = doc[block]["worst_linear_per_pose"]
        assert doc[block]["worst_linear_pose"] == max(per_pose, key=per_pose.get)


def test_a_validation_report_without_contributions_is_written(tmp_path, capsys):
    """Regression: a validate report (no contributions) drew its ellipsoid with no rows."""
    spec = EXAMPLES / "puma560_dh.toml"
    table = tmp_path / "t.toml"
    assert main(["synthesize", str(spec), "--output", str(table), "--quiet"]) == 0
    assert main(["validate", str(spec), "--tolerances", str(table), "--samples", "200",
                 "--report", str(tmp_path / "r"), "--quiet"]) == 0  # fmt: skip
    assert (tmp_path / "r" / "report.html").exists()
