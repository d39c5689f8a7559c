"""[synthesis.statistical] through the study commands (issue 12, points 4-5): the statistical
table beside the worst-case one, the rate of a given table, the report."""

import json

import pytest

from mechtol.cli import main

STUDY = '''name = "PUMA statistical"
[mechanism]
robot = "puma560"
[tolerances]
vary = ["a2", "a3", "d3", "d4", "alpha2", "alpha3"]
minimum = { "*" = "1 um", "alpha*" = "0.5 arcsec" }
[poses]
sample = { count = 60, seed = 2 }
[accuracy]
bound = "50 um"
[synthesis.statistical]
reject_rate = "1000 ppm"
'''


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    d = tmp_path_factory.mktemp("stat")
    spec = d / "s.toml"
    spec.write_text(STUDY)
    return spec, d


def _json(capsys, *argv):
    code = main([str(a) for a in argv])
    return code, json.loads(capsys.readouterr().out)


def test_synthesize_gives_the_statistical_table_beside_the_worst_case_one(run, capsys):
    spec, _ = run
    code, doc = _json(capsys, "synthesize", spec, "--json", "--quiet")
    stat = doc["statistical"]
    assert code == 0 and stat["rate"]["worst_rate"] <= 1e-3  # certified, every pose
    tol = stat["tolerances"]
    worst = {n: v["si"] for n, v in doc["tolerances"].items()}
    for n, v in tol.items():  # gains over the issued worst-case table, as printed
        assert v["gain"] == pytest.approx(v["si"] / worst[n], rel=1e-9) and v["gain"] > 1
    assert stat["gain_geometric_mean"] > 1.5
    mc = stat["monte_carlo"]
    assert mc["model"] == "nonlinear" and len(mc["rate_per_pose"]) == 3


def test_validate_judges_a_table_by_the_statistical_target(run, capsys):
    spec, d = run
    _, doc = _json(capsys, "synthesize", spec, "--json", "--quiet")
    for scale, code_want in ((1.0, 0), (1.5, 4)):
        lines = []
        for n, v in doc["statistical"]["tolerances"].items():  # lengths in um, twists arcsec
            q, unit = (v["si"] * 206264.80624709636, "arcsec") if n.startswith("alpha") else (
                v["si"] * 1e6, "um")  # fmt: skip
            lines.append(f'"{n}" = "{q * scale:.6g} {unit}"')
        table = d / f"t{scale}.toml"
        table.write_text("[tolerances]\n" + "\n".join(lines) + "\n")
        code, val = _json(capsys, "validate", spec, "--tolerances", table, "--samples", "500",
                          "--json", "--quiet")  # fmt: skip
        assert code == code_want, (scale, val["statistical"]["rate"]["worst_rate"])
        assert val["statistical"]["passed"] is (code_want == 0)
        assert not val["passed"] or code_want == 0


def test_the_report_has_the_statistical_sections(run, capsys):
    spec, d = run
    assert main(["synthesize", str(spec), "--report", str(d / "r"), "--quiet"]) == 0
    md = (d / "r" / "report.md").read_text()
    assert "Statistical table" in md and "Reject rate per pose" in md
    assert "Share of robots that fail at one pose or more" in md
    assert (d / "r" / "statistical_histogram.png").exists()  # its error, C marked


def test_separate_position_and_orientation_bounds_take_a_statistical_target(tmp_path, capsys):
    """Regression: the statistical synthesis read the worst-case methods' (pose, block) rows
    as poses; with both bounds the union of the two blocks' rates meets the target."""
    from pathlib import Path

    pose = Path(__file__).resolve().parents[1] / "examples" / "puma560_pose.toml"
    text = pose.read_text().replace("count = 100", "count = 20").replace(
        "[synthesis]", '[synthesis.statistical]\nreject_rate = "1000 ppm"\nper = "pose"\n\n'
        '[synthesis]')  # the blocks' rates per pose (the target per robot: elsewhere)
    spec = tmp_path / "s.toml"
    spec.write_text(text)
    code, doc = _json(capsys, "synthesize", spec, "--json", "--quiet")
    rate = doc["statistical"]["rate"]
    assert code == 0 and rate["worst_rate"] <= 1e-3
    assert doc["statistical"]["gain_geometric_mean"] > 1
    per = rate["per_block"]  # each requirement its own rate, their sum the pose's bound
    assert set(per) == {"position", "orientation"}
    for pose, total in rate["rate_per_pose"].items():
        parts = per["position"]["rate_per_pose"][pose] + per["orientation"]["rate_per_pose"][pose]
        assert total == pytest.approx(min(parts, 1.0), rel=1e-12)


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ('bound = "50 um"', 'bound = "50 um"\norientation_length = "100 mm"',
         r"accuracy\.orientation_length: .* use accuracy\.orientation_bound"),
        ('reject_rate = "1000 ppm"', 'reject_rate = "1000 ppm"\ndistribution = "truncnormal"\n'
         'k = { "*" = 2, "alpha*" = 6 }', r"synthesis\.statistical\.k: a truncated normal"),
        ("[synthesis.statistical]", '[synthesis]\nobjective = "cost"\n[synthesis.cost]\n'
         'model = "reciprocal"\n[synthesis.statistical]', r"synthesis\.objective = 'cost'"),
    ],
)
def test_combinations_the_statistical_table_cannot_take_are_refused_with_their_line(
    tmp_path, capsys, old, new, message
):
    """A fuzzing pass found these hanging, failing in the solver, or refused without a key."""
    import re

    spec = tmp_path / "s.toml"
    spec.write_text(STUDY.replace(old, new))
    assert main(["synthesize", str(spec), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert re.search(rf"{re.escape(str(spec))}:\d+: {message}", err), err


def test_a_tiny_reject_rate_gives_a_table(tmp_path, capsys):
    """Regression (fuzzing): '10 ppb' sent the local step through a degenerate point
    (LinAlgError, exit 3); the certified table before that step is issued."""
    spec = tmp_path / "s.toml"
    spec.write_text(STUDY.replace('"1000 ppm"', '"10 ppb"'))
    code, doc = _json(capsys, "synthesize", spec, "--json", "--quiet")
    assert code == 0 and doc["statistical"]["rate"]["worst_rate"] <= 1e-8


def _solve_times_dropped(doc):
    if isinstance(doc, dict):
        return {k: _solve_times_dropped(v) for k, v in doc.items() if not k.endswith("_time")}
    if isinstance(doc, list):
        return [_solve_times_dropped(v) for v in doc]
    return doc


def test_the_tables_do_not_depend_on_the_blas_thread_count(tmp_path):
    """Regression (issue 30): with one BLAS thread SLSQP's local step took another path (its
    LAPACK calls round differently), left the trust region a free tolerance needs and issued
    nothing ("could not be certified"); with two it succeeded.  Property: one and two BLAS
    threads give the same JSON, bit for bit, apart from the timings."""
    import os
    import subprocess
    import sys

    spec = tmp_path / "s.toml"
    spec.write_text(STUDY.replace('"1000 ppm"', '"10 ppb"'))
    docs = []
    for threads in ("1", "2"):
        env = dict(os.environ, OPENBLAS_NUM_THREADS=threads, OMP_NUM_THREADS=threads)
        cmd = [sys.executable, "-m", "mechtol.cli", "synthesize", str(spec), "--json", "--quiet"]
        out = subprocess.run(cmd, env=env, capture_output=True, text=True)
        assert out.returncode == 0, out.stderr
        docs.append(_solve_times_dropped(json.loads(out.stdout)))
    assert docs[0] == docs[1]


def test_the_share_of_robots_is_said_beside_the_worst_pose_and_validated_as_declared(
        run, capsys):  # fmt: skip
    """The printed rate is said to be the worst pose's; the share of robots that fail at one
    pose or more is given with its interval, and validate samples the declared (normal)
    errors: its Monte Carlo of robots agrees with that share, and its verdicts are apart."""
    spec, d = run
    _, doc = _json(capsys, "synthesize", spec, "--json", "--quiet")
    robots, rate = doc["statistical"]["robots"], doc["statistical"]["rate"]
    assert rate["per"] == "pose" and robots["per"] == "robot"
    # normal errors at 1000 ppm: importance sampling is sharper than 10⁶ plain robots
    assert robots["method"] == "importance sampling" and robots["robots"] == 200_000
    assert robots["interval"][1] - robots["interval"][0] < 0.1 * robots["estimate"]
    lo, hi = robots["interval"]
    assert robots["certified_lower"] <= hi and lo <= robots["certified_upper"]
    assert robots["certified_lower"] == pytest.approx(rate["worst_rate"], rel=1e-3)
    assert robots["estimate"] > rate["worst_rate"]  # 60 poses: more robots than one pose's
    assert robots["interval"][1] <= 1e-3  # the target counts robots (per = "robot")
    full = doc["statistical"]["robots_full_model"]  # the same robots' check, full model
    assert full["model"] == "nonlinear" and full["robots"] == 200_000
    assert full["interval"][0] <= robots["interval"][1] and robots["interval"][0] <= full[
        "interval"][1]  # the linear model is the full one's to first order  # fmt: skip
    assert main(["synthesize", str(spec), "--quiet"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "at the worst pose (P" in text and "ppm of robots [" in text
    table = d / "robots.toml"
    assert main(["synthesize", str(spec), "--output", str(table), "--quiet"]) == 0
    capsys.readouterr()
    lines = tomllib_loads(table)
    header = table.read_text().splitlines()[0]
    assert "at the worst pose (P" in header and "ppm of robots [" in header
    code, val = _json(capsys, "validate", spec, "--tolerances", table, "--samples", "20000",
                      "--json", "--quiet")  # fmt: skip
    mc = val["monte_carlo"]["nonlinear"]
    assert code in (0, 4) and lines
    for model in ("linear", "nonlinear"):  # normal errors, not uniform ones: about the share
        m = val["monte_carlo"][model]
        assert m["reject_interval"][0] < val["statistical"]["robots"]["interval"][1]
        assert val["statistical"]["robots"]["interval"][0] < m["reject_interval"][1]
    assert mc["samples"] == 20000
    assert main(["validate", str(spec), "--tolerances", str(table), "--samples", "2000",
                 "--quiet"]) in (0, 4)  # fmt: skip
    out = " ".join(capsys.readouterr().out.split())
    assert "worst case: exceeds C" in out and "statistical: " in out and "of robots? " in out
    assert "passed" not in out


def tomllib_loads(path):
    import tomllib

    return tomllib.loads(path.read_text())["tolerances"]
