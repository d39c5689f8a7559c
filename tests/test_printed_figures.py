"""Issue 23, point 4: every figure `synthesize --compare`, `validate` and `certify` print is
checked here by an independent computation: every corner enumerated (3 tolerances, 8
corners), the full model by the chain's own forward kinematics, the volumes from the printed
texts, the contributions by their definition, the Monte Carlo samples drawn again, the
region's worst by a grid, the counterexample re-evaluated.  A mutated figure (a worst
nonlinear value returned as the linear one, a volume of the unrounded box) fails a test."""

import itertools
import json
import re

import numpy as np
import pytest
from inputs import DH_STUDY, write

from mechtol.cli import main
from mechtol.study import load_study
from mechtol.units import parse_quantity

# a joint offset among the tolerances: the full model then differs from the linear one (a
# length's effect is exactly linear), so a figure of one printed for the other fails
STUDY = DH_STUDY.replace('[sweep]', '[synthesis]\ncompare = ["exact", "caro-modified", '
                         '"sufficient", "zhu"]\n\n[sweep]').replace(
    'vary = ["a1", "a2", "a3"]\nminimum = "1 um"',
    'vary = ["a1", "a2", "theta2"]\nminimum = { "a*" = "1 um", "theta*" = "1 arcsec" }')


def _si(study, name, text):
    return parse_quantity(text, "angle" if study.is_angle(name) else "length")


def _independent(study, table):
    """Worst linear and full-model error / C over every corner and pose, by brute force."""
    chain, names = study.chain, study.variables
    Q = study.mechanism.poses.values
    rows = ["xyz".index(a) for a in study.mechanism.axes]
    p0 = chain.forward(Q)[:, rows]
    J = study.sensitivity.jacobians
    lin = full = 0.0
    for signs in itertools.product((-1.0, 1.0), repeat=len(names)):
        d = np.asarray(signs) * table
        lin = max(lin, float(np.linalg.norm(J @ d, axis=1).max()))
        values = {n: chain.values[n] + v for n, v in zip(names, d)}
        moved = chain.forward(Q, values)[:, rows]
        full = max(full, float(np.linalg.norm(moved - p0, axis=1).max()))
    return lin / study.bound, full / study.bound


@pytest.fixture(scope="module")
def compared(tmp_path_factory):
    path = write(tmp_path_factory.mktemp("cmp"), STUDY)
    study = load_study(path)
    return path, study


def test_every_comparison_figure_is_the_printed_tables(compared, capsys):
    path, study = compared
    assert main(["synthesize", str(path), "--compare", "--json", "--quiet"]) == 0
    doc = json.loads(capsys.readouterr().out)
    rows = {r["method"]: r for r in doc["comparison"]}
    assert list(rows) == ["exact", "caro-modified", "sufficient", "zhu"]
    headline = [doc["tolerances"][n]["text"] for n in study.variables]
    assert rows["exact"]["texts"] == headline  # the headline, not solved again
    for method, row in rows.items():
        if row["failed"]:
            assert row["rejects"] is None and row["worst_linear_over_C"] is None
            assert row["note"], method
            continue
        table = np.array([_si(study, n, t) for n, t in zip(study.variables, row["texts"])])
        lin, full = _independent(study, table)
        assert row["worst_linear_over_C"] == pytest.approx(lin, rel=1e-9), method
        assert row["worst_nonlinear_over_C"] == pytest.approx(full, rel=1e-6), method
        assert row["volume_m^l"] == pytest.approx(float(np.prod(2 * table)), rel=1e-12)
        assert row["rejects"] == (lin > 1 + 1e-6 or full > 1 + 1e-6), method
    assert rows["zhu"]["failed"] and "minimum" in rows["zhu"]["note"]  # zhu takes no minimum


def test_the_printed_rows_and_contributions_are_the_verified_ones(compared, capsys):
    path, study = compared
    assert main(["synthesize", str(path), "--compare", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert main(["synthesize", str(path), "--compare", "--json", "--quiet"]) == 0
    doc = json.loads(capsys.readouterr().out)
    rows = [r for r in doc["comparison"] if not r["failed"]]
    ref = rows[0]["volume_m^l"]
    for r in rows:  # method, volume ratio, worst linear, worst full model, rejects
        line = next(x for x in out.splitlines() if re.match(rf"\W*{re.escape(r['method'])}\s", x))
        cells = [c.strip() for c in re.split(r"[│|]", line) if c.strip()]
        assert cells[1] == f"{r['volume_m^l'] / ref:.4g}"
        assert cells[2:5] == [f"{r['worst_linear_over_C']:.4f}",
                              f"{r['worst_nonlinear_over_C']:.4f}",
                              "yes" if r["rejects"] else "no"]  # fmt: skip
    zhu = next(x for x in out.splitlines() if re.match(r"\W*zhu\s", x))
    assert "failed:" in zhu and "nan" not in zhu and " no " not in zhu
    # the contributions: of the printed table at its worst pose and corner, summing to 100
    table = np.array([doc["tolerances"][n]["si"] for n in study.variables])
    J = study.sensitivity.jacobians
    best = max((float(np.linalg.norm(J[k] @ (np.array(s) * table))), k, s)
                for k in range(len(J))
                for s in itertools.product((-1.0, 1.0), repeat=len(table)))  # fmt: skip
    _, k, s = best
    parts = J[k] * (np.array(s) * table)
    e = parts.sum(axis=1)
    want = 100 * (parts.T @ e) / (e @ e)
    got = np.array([doc["contributions_percent"][n] for n in study.variables])
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)
    assert got.sum() == pytest.approx(100.0)
    for n, c in zip(study.variables, got):  # as printed in the table, 1 decimal
        row = next(x for x in out.splitlines() if re.match(rf"\W*{re.escape(n)}\s", x))
        assert row.rstrip(" │|").split()[-1] == f"{c:.1f}"


# validate and certify: the same brute force, and the Monte Carlo samples drawn again here
def _table_file(folder, study, texts):
    lines = [f'{n} = "{t}"' for n, t in zip(study.variables, texts)]
    path = folder / "table.toml"
    path.write_text("[tolerances]\n" + "\n".join(lines) + "\n", encoding="utf-8")
    return path


def _mc_errors(study, table, samples, model):
    """Worst error / C of each sample: the stream mechtol draws (seed 0, uniform in the box
    as -1 + 2u), evaluated here by the Jacobians or the chain's forward kinematics."""
    dx = (np.random.default_rng(0).random((samples, len(table))) * 2.0 - 1.0) * table
    J, Q = study.sensitivity.jacobians, study.mechanism.poses.values
    if model == "linear":
        return np.linalg.norm(np.einsum("knl,ml->mkn", J, dx), axis=2).max(axis=1) / study.bound
    chain, k = study.chain, len(Q)
    rows = ["xyz".index(a) for a in study.mechanism.axes]
    values = {n: chain.values[n] + np.repeat(dx[:, i], k) for i, n in enumerate(study.variables)}
    moved = chain.forward(np.tile(Q, (samples, 1)), values)[:, rows]
    e = np.linalg.norm(moved - np.tile(chain.forward(Q)[:, rows], (samples, 1)), axis=1)
    return e.reshape(samples, k).max(axis=1) / study.bound


def _wilson_upper(n, z=1.959964):  # no reject in n: the Wilson interval is [0, z²/(n + z²)]
    return z * z / (n + z * z)


def _cells(out, label):
    line = next(x for x in out.splitlines() if label in x)
    return [c.strip() for c in re.split(r"[│|]", line) if c.strip()][1:]


@pytest.mark.parametrize("texts", [("17.8 um", "16.9 um", "20 arcsec"),
                                   ("10 um", "25 um", "0.05 deg")])  # fmt: skip
def test_every_validation_figure_is_the_independent_one(compared, tmp_path, capsys, texts):
    path, study = compared
    tol = _table_file(tmp_path, study, texts)
    table = np.array([_si(study, n, t) for n, t in zip(study.variables, texts)])
    n = 500
    args = ["validate", str(path), "--tolerances", str(tol), "--samples", str(n), "--quiet"]
    code = main([*args, "--json"])
    doc = json.loads(capsys.readouterr().out)
    lin, full = _independent(study, table)
    C = study.bound
    assert doc["worst_linear_m"] == pytest.approx(lin * C, rel=1e-9)
    assert doc["worst_nonlinear_m"] == pytest.approx(full * C, rel=1e-6)
    J = study.sensitivity.jacobians
    pose_worst = [max(np.linalg.norm(J[k] @ (np.array(s) * table))
                      for s in itertools.product((-1.0, 1.0), repeat=3)) for k in range(len(J))]
    assert doc["worst_linear_pose"] == f"P{int(np.argmax(pose_worst)) + 1}"
    for model in ("linear", "nonlinear"):
        e = _mc_errors(study, table, n, model)
        got = doc["monte_carlo"][model]
        assert got["rejects"] == int(np.sum(e > 1)), model
        assert got["reject_rate"] == pytest.approx(np.mean(e > 1), abs=1e-12)
        assert got["max_error_over_C"] == pytest.approx(e.max(), rel=1e-6)
        if got["rejects"] == 0:
            assert got["reject_interval"] == [0.0, pytest.approx(_wilson_upper(n), rel=1e-9)]
        assert got["max_error_over_C"] <= lin * (1 + 1e-9)  # inside the box: ≤ its corners
    passed = lin <= 1 and full <= 1 and all(doc["monte_carlo"][m]["rejects"] == 0
                                             for m in ("linear", "nonlinear"))  # fmt: skip
    assert doc["passed"] is passed and code == (0 if passed else 4)  # 4: rejects
    # the text prints the same figures
    main(args)
    out = capsys.readouterr().out
    assert _cells(out, "exact worst case, linear")[0] == f"{lin * C * 1e6:.4f} µm"
    assert _cells(out, "full model at the corners")[0] == f"{full * C * 1e6:.4f} µm"
    for model in ("linear", "nonlinear"):
        got = doc["monte_carlo"][model]
        worst, rate, yld = _cells(out, f"Monte Carlo ({model}, {n:,} robots, uniform)")
        assert worst == f"{got['max_error_over_C'] * C * 1e6:.4f} µm"
        if got["rejects"] == 0:
            assert rate == f"0 of {n} (95 % upper bound {_wilson_upper(n):.3%})"
        assert yld == f"{1 - got['rejects'] / n:.4%}"
    assert ("passed: no rejects" in out) is passed


def _region_max(study, table, region, per_axis=7):
    """The full model's worst error over a grid of the region and every corner (a lower
    bound of the true worst)."""
    chain = study.chain
    rows = ["xyz".index(a) for a in study.mechanism.axes]
    Q = np.stack(np.meshgrid(*(np.linspace(lo, hi, per_axis) for lo, hi in region),
                             indexing="ij"), -1).reshape(-1, len(region))  # fmt: skip
    p0 = chain.forward(Q)[:, rows]
    worst = 0.0
    for signs in itertools.product((-1.0, 1.0), repeat=len(table)):
        values = {n: chain.values[n] + s * t for n, s, t in zip(study.variables, signs, table)}
        worst = max(worst, float(np.linalg.norm(chain.forward(Q, values)[:, rows] - p0,
                                                axis=1).max()))  # fmt: skip
    return worst


REGION_STUDY = STUDY.replace("joints = [[0, 30, -60], [20, 10, 40], [-30, 45, 30]]",
                             "joints = [[0, 30, -60], [20, 10, 40], [-30, 45, 30]]\n"
                             "region = { ranges = [[-10, 10], [0, 30], [-60, -30]] }")  # fmt: skip


@pytest.mark.parametrize("texts", [("10 um", "10 um", "10 arcsec"),
                                   ("17.8 um", "26.9 um", "20 arcsec")])  # fmt: skip
def test_every_certify_figure_is_the_independent_one(tmp_path, capsys, texts):
    path = write(tmp_path, REGION_STUDY)
    study = load_study(path)
    tol = _table_file(tmp_path, study, texts)
    table = np.array([_si(study, n, t) for n, t in zip(study.variables, texts)])
    args = ["certify", str(path), "--tolerances", str(tol), "--quiet"]
    main([*args, "--json"])
    doc = json.loads(capsys.readouterr().out)
    region = np.radians(np.array(doc["region"]))
    seen = _region_max(study, table, region)
    C = study.bound
    assert doc["requirement_m"] == pytest.approx(C, rel=1e-12)
    assert seen <= doc["bound_m"] * (1 + 1e-9)  # the upper bound holds
    assert doc["sampled_worst_m"] <= doc["bound_m"] * (1 + 1e-9)
    if doc["verdict"] == "certified":
        assert doc["bound_m"] <= C and doc["counterexample"] is None
    else:
        assert doc["verdict"] == "violated"
        ce = doc["counterexample"]
        q = np.radians(np.array(ce["pose"]))[None]
        values = {n: study.chain.values[n] + s * t
                  for n, s, t in zip(study.variables, ce["corner"], table)}  # fmt: skip
        e = float(np.linalg.norm(study.chain.forward(q, values) - study.chain.forward(q)))
        assert ce["error_m"] == pytest.approx(e, rel=1e-9) and e > C  # a real counterexample
        assert doc["sampled_worst_m"] == pytest.approx(e, rel=1e-9)
    main(args)
    out = capsys.readouterr().out
    assert _cells(out, "verdict")[0] == doc["verdict"]
    assert _cells(out, "upper bound of the worst error")[0] == f"{doc['bound_m'] * 1e6:.4f} µm"
    assert _cells(out, "worst error found")[0] == f"{doc['sampled_worst_m'] * 1e6:.4f} µm"
    if doc["counterexample"] is not None:
        shown = ", ".join(f"{v:g}" for v in np.round(doc["counterexample"]["pose"], 6))
        assert _cells(out, "counterexample pose")[0] == f"({shown}) deg"
        signs = " ".join("+" if s > 0 else "−" for s in doc["counterexample"]["corner"])
        assert _cells(out, "counterexample corner")[0] == signs


def test_the_headline_figures_are_the_printed_tables(compared, capsys):
    """The table's nominal values (the chain's, in the study's units), and the verified worst
    errors of the printed texts by brute force, as the caption prints them."""
    path, study = compared
    assert main(["synthesize", str(path), "--quiet"]) == 0
    out = capsys.readouterr().out
    texts = {}
    for n in study.variables:
        row = next(x for x in out.splitlines() if re.match(rf"\W*{re.escape(n)}\s", x))
        name, nominal, text, _ = [c.strip() for c in re.split(r"[│|]", row) if c.strip()]
        v = study.chain.values[n]  # a drawing's units: deg (the study's angle unit), mm
        assert nominal == (f"{np.degrees(v) + 0:g} deg" if study.is_angle(n) else
                           f"{v * 1e3:g} mm")  # fmt: skip
        texts[name] = text
    table = np.array([_si(study, n, texts[n]) for n in study.variables])
    lin, full = _independent(study, table)
    J = study.sensitivity.jacobians
    worst = max(range(len(J)), key=lambda k: max(
        np.linalg.norm(J[k] @ (np.array(s) * table))
        for s in itertools.product((-1.0, 1.0), repeat=len(table))))  # fmt: skip
    caption = " ".join(out.split())
    assert (f"worst error {lin * study.bound * 1e6:.4f} µm (linear, binding at P{worst + 1}), "
            f"{full * study.bound * 1e6:.4f} µm (full model); no rejects") in caption
