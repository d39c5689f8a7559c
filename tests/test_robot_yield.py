"""Statistical tables to a target per robot (issue 26): the share of robots that fail at one
task pose or more, counted by a full-model Monte Carlo written here (own DH forward model,
each robot's errors the same at every pose), is near the target for normal and uniform
errors, and the table is much looser than the worst-case one."""

import json
from pathlib import Path

import numpy as np
import pytest
from inputs import write
from test_calibration_study import STUDY as CALIBRATED
from test_calibration_study import _fk

from mechtol.cli import main
from mechtol.study import load_study
from mechtol.study.workflow import read_tolerances

# the PUMA 560 of the calibration study (Corke's standard DH, a 0.1 m tool)
STUDY = """\
name = "PUMA 560 per robot"

""" + CALIBRATED[CALIBRATED.index("[mechanism]") : CALIBRATED.index("[tolerances]")] + """\
[tolerances]
vary = ["d*", "a*", "alpha*"]
minimum = { "*" = "1 um", "alpha*" = "1 arcsec" }
maximum = { "*" = "0.5 mm", "alpha*" = "0.05 deg" }

[poses]
sample = { count = 10, seed = 3 }

[accuracy]
bound = "50 um"

[synthesis.statistical]
reject_rate = "1 %"
distribution = "DIST"
"""


@pytest.mark.parametrize("kind", ["normal", "uniform"])
def test_the_share_of_robots_that_fail_is_near_the_target(tmp_path, capsys, kind):
    path = write(tmp_path, STUDY.replace("DIST", kind))
    table = tmp_path / "table.toml"
    assert main(["synthesize", str(path), "--output", str(table), "--json", "--quiet"]) == 0
    doc = json.loads(capsys.readouterr().out)
    study = load_study(path)
    d = read_tolerances(study, table)
    rows = np.array([[r.theta, r.d, r.a, r.alpha] for r in study.spec.mechanism.dh], float)
    rows[:, [0, 3]] *= np.pi / 180
    names = [f"{p}{i}" for i in range(1, 7) for p in ("theta", "d", "a", "alpha")]
    idx = [names.index(n) for n in study.variables]
    Q = study.mechanism.poses.values
    gen = np.random.default_rng(2024)
    robots, worst = 20_000, np.zeros(20_000)
    x = (gen.uniform(-1, 1, (robots, len(d))) * d if kind == "uniform"
         else gen.normal(size=(robots, len(d))) * d / 3)  # fmt: skip
    nominal = _fk(rows, Q)  # the nominal tool points, the test's own model
    for k in range(len(Q)):  # each robot's own deviations, at every pose
        dev = np.zeros((robots, 24))
        dev[:, idx] = x
        built = (rows[None] + dev.reshape(robots, 6, 4)).transpose(1, 2, 0)  # per row: (4, m)
        tips = _fk(built, np.repeat(Q[k : k + 1], robots, axis=0))
        worst = np.maximum(worst, np.linalg.norm(tips - nominal[k], axis=1))
    share = float(np.mean(worst > study.bound))
    assert 0.3e-2 <= share <= 1.3e-2, share
    printed = doc["statistical"]["robots"]
    assert printed["interval"][1] <= 1e-2 and abs(share - printed["estimate"]) < 0.3e-2
    gain = doc["statistical"]["gain_geometric_mean"]
    assert gain >= 1.5, gain
    for row in doc["statistical"]["tolerances"].values():  # each against the issued table
        assert row["gain"] == pytest.approx(row["si"] / row["worst_case_si"], rel=1e-12)

    # the printed table's share is recounted after rounding: the robots of its steps up
    steps = doc["statistical"]["rounding"]
    assert steps["rejects_printed"] >= steps["rejects_rounded_down"]
    if printed["method"] == "monte carlo":  # (else importance sampling judged the steps)
        assert steps["rejects_printed"] == printed["rejects"]


def test_over_a_region_the_share_says_it_covers_the_sampled_postures_only(tmp_path):
    """A region study: the share of robots is that of its sampled postures, said literally in
    the caption and the JSON (the region between them is certify's); beside it, the share at
    those and 1,000 more postures drawn from the region."""
    from types import SimpleNamespace

    from mechtol.cli.statistical import statistical_tables
    from mechtol.study.statistical import statistical_validation
    from mechtol.tolerancing.synthesis import synthesize_tolerances

    text = (Path(__file__).parents[1] / "examples" / "puma560_region.toml").read_text()
    path = tmp_path / "region.toml"
    path.write_text(text + '\n[synthesis.statistical]\nreject_rate = "1 %"\n')
    study = load_study(path)
    table = 2.5 * synthesize_tolerances(study.problem).tolerances  # rejects about 1 %
    stat = statistical_validation(study, table, study.statistical)
    said = "the 40 sampled postures of the region (not the region between them)"
    assert stat.to_dict()["task"] == said
    result = SimpleNamespace(study=study, statistical=stat)
    caption = " ".join(statistical_tables(result)[0].caption.split())
    assert f"fail at one of {said} or more" in caption
    dense, robots = stat.robots_region, stat.robots
    assert dense.poses == 1040 and "at these and 1,000 more postures drawn from the region" \
        in caption  # fmt: skip
    assert dense.interval[1] >= robots.interval[0] and robots.estimate > 1e-4
