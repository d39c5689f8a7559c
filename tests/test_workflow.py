"""A study builds its tolerance problem once: every step of ``synthesize`` reuses it."""

from pathlib import Path

import numpy as np

import mechtol.tolerancing.problem as problem_module
from mechtol.study import load_study
from mechtol.study.workflow import synthesize, validate
from mechtol.tolerancing.validation import validate_box

PANDA = Path(__file__).resolve().parents[1] / "examples" / "panda_urdf.toml"


def test_the_panda_study_computes_each_poses_corners_once(monkeypatch):
    # 7-joint URDF arm, 48 joint-origin tolerances, 200 sampled postures: the synthesis, the
    # rounding and its re-verification (validations) and the comparison share one problem
    calls = []
    real = problem_module.candidate_corners_batch
    monkeypatch.setattr(  # counts the poses whose corners are enumerated
        problem_module, "candidate_corners_batch", lambda J: calls.extend([1] * len(J)) or real(J)
    )
    study = load_study(PANDA)
    assert len(study.variables) == 48 and len(study.mechanism.poses) == 200
    r = synthesize(study, compare=True)
    assert len(calls) == 200
    # the issued table is the box rounded down (3 significant digits), verified as printed; a
    # value within the solver's accuracy (1e-9) below a drawable one is issued on it (the
    # maximum 500 arcsec of panda_joint8.yaw, solved to 2.42406840e-3 of 2.42406841e-3 rad)
    assert r.validation.passed and np.all(r.tolerances <= r.box.tolerances * (1 + 1e-9))
    assert {m.method for m in r.comparison} == {"exact", "sufficient"}
    # no tolerance left its bounds, and the issued table passes an independent re-validation
    assert np.all(r.tolerances >= study.minimum * (1 - 1e-12))
    assert np.all(r.tolerances <= study.maximum * (1 + 1e-12))
    again = validate_box(study.mechanism, r.tolerances, study.bound)
    assert again.passed and again.worst_nonlinear == r.validation.worst_nonlinear


def test_validate_builds_the_problem_once(monkeypatch):
    calls = []
    real = problem_module.candidate_corners_batch
    monkeypatch.setattr(  # counts the poses whose corners are enumerated
        problem_module, "candidate_corners_batch", lambda J: calls.extend([1] * len(J)) or real(J)
    )
    path = Path(__file__).resolve().parents[1] / "examples" / "ur5_urdf.toml"
    study = load_study(path)
    table = synthesize(study).tolerances
    calls.clear()
    v = validate(study, table, samples=200)  # the study's problem (Study.problem): built once
    assert len(calls) == 0 and v.passed
    fresh = load_study(path)
    v = validate(fresh, table, samples=200)
    assert len(calls) == len(fresh.mechanism.poses) and v.passed
