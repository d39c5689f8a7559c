"""The study glue of certify: a study's table over a region, in the study's units, and the
synthesis that certifies its issued table."""

import json

import numpy as np
import pytest

from mechtol import InputError
from mechtol.certification import certify
from mechtol.study import load_study
from mechtol.study.certify import certify_study, study_region, synthesize_certified_study

SPEC = """name = "2R certified"

[mechanism]
angle_unit = "deg"
dh = [{ a = 0.5 }, { a = 0.3 }]

[tolerances]
vary = ["a1", "a2", "theta2"]
step = { "*" = "0.1 um", "theta2" = "0.5 arcsec" }

[poses]
joints = [[0, 30], [45, 60], [90, 120]]
axes = "xy"

[accuracy]
bound = "20 um"

[report]
length_unit = "um"
angle_unit = "arcsec"
"""


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    f = tmp_path_factory.mktemp("cert") / "s.toml"
    f.write_text(SPEC)
    return load_study(f)


def test_region_in_the_study_angle_unit(study):
    r = study_region(study, [[0, 90], [10, 170]])
    assert np.allclose(np.degrees(r.hi), [90, 170])
    with pytest.raises(InputError, match=r"no \[poses\] region"):
        study_region(study)  # the study file has none


def test_certify_study_json_in_the_issue_format(study):
    region = study_region(study, [[0, 0], [10, 170]])
    ok = certify_study(study, [5e-6, 5e-6, 2e-5], region)
    doc = json.loads(json.dumps(ok.to_dict()))
    assert {"verdict", "bound_m", "sampled_worst_m", "counterexample", "boxes",
            "time_s"} <= set(doc)  # fmt: skip
    assert doc["verdict"] == "certified" and doc["counterexample"] is None
    assert doc["region"] == [[0.0, 0.0], [pytest.approx(10), pytest.approx(170)]]
    bad = certify_study(study, [9e-6, 9e-6, 4e-5], region).to_dict()
    assert bad["verdict"] == "violated" and bad["counterexample"]["error_m"] > 20e-6
    # the pose in degrees, as the study file writes joint values
    assert 10 - 1e-9 <= bad["counterexample"]["pose"][1] <= 170 + 1e-9
    assert set(bad["counterexample"]) == {"pose", "corner", "error_m"}


def test_the_issued_table_is_certified(study):
    region = study_region(study, [[0, 0], [10, 170]])
    r = synthesize_certified_study(study, region, samples=4)
    assert r.certified and r.issued.passed
    # what is printed is what was certified: the issued SI values, re-certified
    again = certify(study.mechanism, r.issued.tolerances, region, study.bound)
    assert again.certified and np.array_equal(r.table.tolerances, r.issued.tolerances)
    doc = json.loads(json.dumps(r.to_dict()))
    assert doc["certificate"]["verdict"] == "certified" and doc["rounds"] >= 1
