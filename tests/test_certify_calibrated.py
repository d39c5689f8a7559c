"""Certification of a calibrated robot's table over a region (issue 25, point 6): the bound of
the residual ``J(q) T (δ, ε)`` over the region holds against a dense search of the calibrated
problem built at each pose, the worst robot found is re-evaluated by a calibration simulated
here (own DH model, own Gauss–Newton), and the CLI certifies what ``synthesize --certify``
issues."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from inputs import write
from test_calibration_study import STUDY as CALIBRATED
from test_calibration_study import OwnCalibration

from mechtol import Poses, ToleranceProblem
from mechtol.certification import Region, certify
from mechtol.cli import main
from mechtol.study import load_study

# joints 2 and 3 move over 60° each, the wrist fixed: a region a test certifies in seconds
REGION = ('region = { ranges = [[10, 10], [20, 80], [-80, -20], [30, 30], [-40, -40], '
          '[0, 0]], count = 8, seed = 1 }')  # fmt: skip
STUDY = CALIBRATED.replace("sample = { count = 12, seed = 1 }", REGION)


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    return load_study(write(tmp_path_factory.mktemp("calreg"), STUDY))


def _region(study) -> Region:
    return Region(study.region[:, 0], study.region[:, 1])


_TABLES: dict = {}


def _table(study, scale: float) -> np.ndarray:
    """The study's exact table at ``scale`` × C (the noise as declared), made once."""
    from mechtol import synthesize_tolerances

    key = (id(study), scale)
    if key not in _TABLES:
        p = study.problem
        acc = p.accuracy.__class__(p.accuracy.bound * scale)
        _TABLES[key] = np.asarray(synthesize_tolerances(p.with_accuracy(acc)).tolerances, float)
    return _TABLES[key]


def _at(study, Q):
    """The calibrated problem built at poses ``Q`` (after_calibration, not certify's map)."""
    base = study.uncalibrated_problem
    prob = ToleranceProblem.of(base.mechanism.with_poses(Poses(Q)), base.accuracy)
    return prob.with_constraints(base.constraints).after_calibration(study.calibration)


def test_the_residual_map_is_after_calibrations_at_every_pose(study):
    Q = _region(study).sample(50, 3)
    cal = _at(study, Q)
    unc = ToleranceProblem.of(study.uncalibrated_problem.mechanism.with_poses(Poses(Q)),
                              study.accuracy)  # fmt: skip
    T = study.problem.mechanism.mixing()
    mapped = unc.jacobians @ T
    assert np.allclose(mapped, cal.jacobians, rtol=0, atol=1e-9 * np.abs(cal.jacobians).max())
    # an identified deviation cancels exactly: its column is zero
    S = [study.variables.index(n) for n in study.calibration.identify]
    assert not np.any(T[:, S])


def test_the_bound_holds_and_the_worst_robot_is_a_real_one(study):
    C = study.bound
    d = _table(study, 0.8)
    c = certify(study.problem, d, _region(study), rtol=0.005, time_budget=60)
    assert c.model == "linear calibration model"
    assert c.verdict == "certified" and c.bound <= C
    # a dense search of the calibrated problem, built pose by pose, stays below the bound
    Q = _region(study).sample(3000, 5)
    errs, _ = _at(study, Q).worst_corners(d)
    dense = float(errs.max() * study.accuracy.scale)
    assert dense <= c.bound
    assert dense >= 0.98 * c.sampled_worst  # the samples found the worst, about
    assert c.bound <= dense * 1.01  # and the bound is tight (rtol)
    # the worst robot found, calibrated by the own simulation, does what the tool says
    own = OwnCalibration(study)
    own.QT = c.pose[None]
    n = len(own.names)
    order = [study.variables.index(name) for name in own.names]  # its own parameter order
    x, eps = (c.corner[:n] * d[:n])[order], c.corner[n:] * d[n:]
    assert own.error(x, eps)[0] == pytest.approx(c.full_model_worst, rel=1e-6)
    assert c.full_model_worst <= C


def test_a_table_from_too_few_poses_is_violated_between_them(study):
    C = study.bound
    few = _at(study, _region(study).sample(3, 9))
    from mechtol import synthesize_tolerances

    d = np.asarray(synthesize_tolerances(few).tolerances, float)
    c = certify(study.problem, d, _region(study), time_budget=60)
    assert c.verdict == "violated"
    err = c.counterexample["error_m"]
    assert err > C and err == max(c.sampled_worst, c.full_model_worst)
    # the linear residual at the counterexample, from the problem built there
    at = _at(study, c.pose[None])
    exact = float(at.worst_corners(d)[0][0] * study.accuracy.scale)  # its worst corner there
    # (the sample's corner is the worst of the sub-box's vertex matrix, near the pose's own)
    assert c.sampled_worst * (1 - 1e-9) <= exact <= c.bound
    # the robot reported does at least that under the full model, or the linear one does
    assert np.linalg.norm(at.jacobians[0] @ (c.corner * d)) <= exact * (1 + 1e-9)
    assert len(c.exceeding) >= 1


def test_the_cli_certifies_what_synthesize_certify_issues(tmp_path, capsys):
    path = write(tmp_path, STUDY)
    table = tmp_path / "table.toml"
    assert main(["synthesize", str(path), "--certify", "--output", str(table), "--quiet",
                 "--json"]) == 0  # fmt: skip
    doc = json.loads(capsys.readouterr().out)
    assert doc["certificate"]["verdict"] == "certified"
    assert doc["certificate"]["model"] == "linear calibration model"
    assert doc["certificate"]["full_model_worst_m"] <= 100e-6
    assert main(["certify", str(path), "--tolerances", str(table), "--quiet", "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["verdict"] == "certified" and again["bound_m"] <= 100e-6
    assert main(["certify", str(path), "--tolerances", str(table), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "linear calibration model" in out and "calibration simulated (full model)" in out


@settings(max_examples=30, deadline=None)
@given(st.integers(1, 10), st.integers(3, 89), st.integers(0, 2**32 - 1))
def test_the_zonotope_radius_bounds_every_corner(l, n_dirs, seed):
    from mechtol.certification.bounds import zonotope_radius
    from mechtol.tolerancing.corners import all_corners

    rng = np.random.default_rng(seed)
    G = rng.normal(size=(3, l)) * rng.uniform(0, 1, (1, l)) ** 3  # uneven columns
    if n_dirs % 3 == 0:
        G[:, 1:] = G[:, :1] * rng.normal(size=l - 1)  # parallel columns: the bound is exact
    w = rng.uniform(0.1, 2, l)
    exact = np.linalg.norm(G @ (all_corners(l) * w).T, axis=0).max()
    bound = float(zonotope_radius(G[None], w)[0])
    assert exact <= bound <= np.linalg.norm(G, axis=0) @ w * (1 + 1e-9)
    if n_dirs % 3 == 0:
        assert bound == pytest.approx(exact, rel=1e-9)


@settings(max_examples=8, deadline=None)
@given(st.floats(0, 1), st.floats(0, 1), st.floats(0.02, 1), st.integers(0, 2**32 - 1))
def test_each_sub_box_bound_holds_over_its_poses(study, u, v, size, seed):
    """Eq. 2 with the multi-affine terms, sub-box by sub-box: above the exact worst corner
    of the calibrated problem built at poses drawn in the sub-box (and at its vertices)."""
    from mechtol.certification.bounds import evaluate_boxes
    from mechtol.certification.certify import _setup

    region = _region(study)
    d = _table(study, 1.0)
    _, b, _, reduced, _ = _setup(study.problem, d, region, None)
    lo, hi = reduced.lo.copy(), reduced.hi.copy()
    for j, f in zip(b.varying, (u, v)):  # a sub-box of the varying joints
        width = (hi[j] - lo[j]) * size
        lo[j] = lo[j] + f * (hi[j] - lo[j] - width)
        hi[j] = lo[j] + width
    upper = evaluate_boxes(b, lo[None], hi[None]).upper[0]
    rng = np.random.default_rng(seed)
    Q = np.vstack([lo + rng.random((60, len(lo))) * (hi - lo), lo, hi])
    errs, _ = _at(study, Q).worst_corners(d)
    assert float(errs.max() * study.accuracy.scale) <= upper
