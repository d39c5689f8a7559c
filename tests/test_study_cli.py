"""``mechtol analyze | synthesize | validate`` on the examples; the offline HTML report."""

import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from mechtol.cli import main
from mechtol.study import load_study
from mechtol.study.workflow import synthesize
from mechtol.tolerancing.validation import worst_case

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
PUMA, UR5 = EXAMPLES / "puma560_dh.toml", EXAMPLES / "ur5_urdf.toml"


@pytest.fixture(scope="module")
def puma_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    code = main(["synthesize", str(PUMA), "--compare", "--report", str(out), "--quiet"])
    return code, out


def test_analyze_prints_indices_and_the_important_parameters(capsys):
    assert main(["analyze", str(PUMA), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["command"] == "analyze" and len(doc["ri2"]) == 200
    assert len(doc["most_restrictive"]) == 5
    # a pure length along the chain moves the tool by exactly its own change: effect 1 m/m
    assert doc["importance"]["d4"] == pytest.approx(1.0)


def test_synthesize_the_urdf_example_gives_a_table_that_passes(capsys):
    assert main(["synthesize", str(UR5), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["passed"] and doc["method"] == "exact" and doc["status"] == "optimal"
    assert len(doc["tolerances"]) == 18
    for t in doc["tolerances"].values():
        assert t["unit"] in ("um", "arcsec") and t["value"] >= 1 - 1e-9  # the minimum, 1 um/arcsec
    # the issued table: exact worst case ≤ C, by the independent brute-force oracle
    st = load_study(UR5)
    d = np.array([t["si"] for t in doc["tolerances"].values()])
    wc = worst_case(st.mechanism, d, st.bound, brute_force=True)  # all 2^18 corners
    assert wc.worst <= 1 + 1e-9 and doc["worst_nonlinear_m"] <= st.bound * (1 + 1e-9)


def test_python_api_gives_the_same_table_as_the_cli():
    r = synthesize(load_study(UR5))
    # the issued table is the box rounded down (3 significant digits), verified as printed
    assert r.validation.passed and np.all(r.tolerances <= r.box.tolerances * (1 + 1e-12))
    assert r.box.worst_error == pytest.approx(1.0, abs=1e-6)


def test_report_has_the_tables_and_embedded_figures(puma_report):
    code, out = puma_report
    assert code == 0
    page = (out / "report.html").read_text()
    for heading in ("Inputs", "Tolerance table", "Worst error per pose", "Comparison of methods"):
        assert f"<h2>{heading}" in page
    assert page.count("data:image/png;base64,") == 4 and "src='http" not in page
    # Pareto first: the tolerance rows by decreasing contribution, with a nominal column
    table = page.split("<h2>Tolerance table")[1].split("</table>")[0]
    assert "<th>nominal</th>" in table
    shares = [float(c) for c in re.findall(r"<td>([\d.]+)</td></tr>", table)]
    assert len(shares) == 11 and shares == sorted(shares, reverse=True)
    # the worst pose of the verdict is listed among the binding poses, with its joint values
    worst = re.search(r"linear, binding at (P\d+)\)", page).group(1)
    binding = page.split("<h2>Binding poses")[1].split("</table>")[0]
    row = re.search(rf"<tr><td>{worst}</td>.*?</tr>", binding).group(0)
    assert re.search(r"\(-?[\d.]+(, -?[\d.e-]+){5}\) deg", row)
    md = (out / "report.md").read_text()
    assert "| a2 |" in md and "(monte_carlo.png)" in md and (out / "monte_carlo.png").exists()


# CI (.ci/run sets CI=true and installs Debian's chromium) never skips it
@pytest.mark.skipif(not shutil.which("chromium") and not os.environ.get("CI"),
                    reason="Debian's chromium is not installed")  # fmt: skip
def test_report_renders_in_headless_chromium(puma_report):
    _, out = puma_report
    dom = subprocess.run(
        ["chromium", "--headless", "--no-sandbox", "--disable-gpu", "--dump-dom",
         (out / "report.html").as_uri()],
        capture_output=True, text=True, timeout=120, check=True,
    ).stdout  # fmt: skip
    assert 'data-figures="4"' in dom  # every embedded figure decoded in the browser
    assert dom.count("<table") >= 5 and "alpha6" in dom


def test_validate_a_drawing_table_and_exit_codes(tmp_path, capsys):
    good = tmp_path / "good.toml"
    good.write_text(_table(1.0))
    assert main(["validate", str(PUMA), "--tolerances", str(good), "--samples", "500",
                 "--json"]) == 0  # fmt: skip
    doc = json.loads(capsys.readouterr().out)
    assert doc["passed"] and doc["monte_carlo"]["nonlinear"]["yield"] == 1.0
    loose = tmp_path / "loose.toml"
    loose.write_text(_table(3.0))  # three times the synthesised box: rejects
    assert main(["validate", str(PUMA), "--tolerances", str(loose), "--samples", "500",
                 "--quiet"]) == 4  # fmt: skip
    bad = tmp_path / "bad.toml"
    bad.write_text(_table(1.0) + 'tool.y = "1 um"\n')
    assert main(["validate", str(PUMA), "--tolerances", str(bad), "--quiet"]) == 1
    assert "bad.toml:13: tolerances.tool.y" in capsys.readouterr().err.replace("\n", "")


def _table(factor: float) -> str:
    # a drawing's table, below the synthesised one (a2 7.6 um, ..., alpha6 12.1 arcsec)
    values = {"a2": "7 um", "a3": "8 um", "d3": "6 um", "d4": "9 um", "alpha1": "1.5 arcsec",
              "alpha2": "2 arcsec", "alpha3": "2.5 arcsec", "alpha4": "11 arcsec",
              "alpha5": "11 arcsec", "alpha6": "12 arcsec", '"tool.z"': "10 um"}  # fmt: skip
    lines = ["[tolerances]"]
    for k, v in values.items():
        num, unit = v.split()
        lines.append(f'{k} = "{float(num) * factor:g} {unit}"')
    return "\n".join(lines) + "\n"


def test_bad_spec_from_the_cli_is_one_line_with_the_place(tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text(PUMA.read_text().replace('bound = "50 um"', 'bound = "50 um"\nbonud = 1'))
    assert main(["analyze", str(f)]) == 1
    err = capsys.readouterr().err
    assert "s.toml:" in err and "accuracy.bonud: unknown key" in err and "Traceback" not in err


def test_a_heuristic_box_with_rejects_is_flagged_by_the_exit_code(capsys):
    # Caro-TB checks one ellipsoid and the sign(V) corner: over 200 poses it breaks C
    assert main(["synthesize", str(PUMA), "--method", "caro", "--json"]) == 4
    doc = json.loads(capsys.readouterr().out)
    assert not doc["passed"] and doc["worst_error_per_pose_m"]["P8"] > 50e-6
    assert main(["synthesize", str(PUMA), "--method", "nope"]) == 2  # argparse usage error
