"""`mechtol certify` and `synthesize --certify` on a study with a [poses] region (issue 13,
points 1-4): verdicts as exit codes, the JSON of the issue, study-file refusals."""

import json
import re
import tomllib
from pathlib import Path

import pytest

from mechtol.cli import main

REGION = Path(__file__).resolve().parents[1] / "examples" / "puma560_region.toml"
C = 50e-6


def _run(capsys, *argv):
    code = main(list(map(str, argv)))
    return code, capsys.readouterr()


@pytest.fixture(scope="module")
def certified_table(tmp_path_factory):
    out = tmp_path_factory.mktemp("cert") / "table.toml"
    assert main(["synthesize", str(REGION), "--certify", "--output", str(out), "--quiet",
                 "--json"]) == 0  # fmt: skip
    return out


def test_synthesize_certify_issues_a_table_that_certify_confirms(certified_table, capsys):
    code, out = _run(capsys, "certify", REGION, "--tolerances", certified_table, "--json")
    doc = json.loads(out.out)
    assert code == 0 and doc["verdict"] == "certified" and doc["counterexample"] is None
    assert doc["sampled_worst_m"] <= doc["bound_m"] <= C
    assert doc["angle_unit"] == "deg" and doc["region"][1] == [0.0, 90.0]
    assert set(doc) >= {"verdict", "bound_m", "sampled_worst_m", "counterexample", "boxes",
                        "time_s"}  # fmt: skip


def test_a_wider_table_is_violated_with_a_counterexample_in_the_region(
    certified_table, tmp_path, capsys
):
    """Every tolerance 5 % wider than a table certified at ≤ C: the error grows by 5 % too
    (it is homogeneous of degree 1 to first order), so some pose must exceed C."""
    table = tomllib.loads(certified_table.read_text())["tolerances"]
    wide = tmp_path / "wide.toml"
    lines = []
    for name, text in table.items():
        value, unit = text.split()
        lines.append(f'"{name}" = "{float(value) * 1.05:.6g} {unit}"')
    wide.write_text("[tolerances]\n" + "\n".join(lines) + "\n")
    code, out = _run(capsys, "certify", REGION, "--tolerances", wide, "--json")
    doc = json.loads(out.out)
    assert code == 4 and doc["verdict"] == "violated"
    ce = doc["counterexample"]
    assert ce["error_m"] > C
    for q, (lo, hi) in zip(ce["pose"], doc["region"]):
        assert lo - 1e-9 <= q <= hi + 1e-9  # in the region, in its degrees


def test_certify_refuses_a_study_without_region_or_with_an_orientation_bound(tmp_path, capsys):
    pose = REGION.parent / "puma560_pose.toml"
    code, out = _run(capsys, "certify", pose, "--tolerances", tmp_path / "none.toml")
    assert code == 1 and "poses.region" in out.err
    text = REGION.read_text().replace('bound = "50 um"',
                                      'bound = "50 um"\norientation_bound = "20 arcsec"')
    spec = tmp_path / "s.toml"
    spec.write_text(text)
    code, out = _run(capsys, "certify", spec, "--tolerances", tmp_path / "none.toml")
    assert code == 1 and re.search(rf"{re.escape(str(spec))}:\d+: accuracy\.orientation_bound",
                                   out.err)  # fmt: skip


@pytest.mark.parametrize("option", [["--time-budget", "0"], ["--max-boxes", "-3"]])
def test_bad_budgets_are_usage_errors(option, capsys):
    code, out = _run(capsys, "certify", REGION, "--tolerances", "t.toml", *option)
    assert code == 2 and option[1] in out.err


def test_an_undecided_run_says_what_it_covered_and_exits_5(certified_table, capsys,
                                                           monkeypatch):  # fmt: skip
    """A budget too small for the region: exit 5; the caption says what share of the region
    is bounded within C and how long it took, and the JSON carries the share.  (Eq. 4 bounds
    this region within C in its first sub-box: eq. 2 alone here, which needs more.)"""
    monkeypatch.setattr("mechtol.certification.arcs.ARC_JOINTS", 0)
    code, out = _run(capsys, "certify", REGION, "--tolerances", certified_table,
                     "--max-boxes", "1")  # fmt: skip
    assert code == 5
    text = " ".join(out.out.split())
    assert re.search(r"UNDECIDED within the budget: \d+\.\d % of the region bounded within C "
                     r"after [\d.e+-]+ s", text)  # fmt: skip
    assert "raise --time-budget or --max-boxes" in text
    code, out = _run(capsys, "certify", REGION, "--tolerances", certified_table,
                     "--max-boxes", "1", "--json")  # fmt: skip
    doc = json.loads(out.out)
    assert code == 5 and doc["verdict"] == "undecided" and 0 <= doc["covered"] < 1
