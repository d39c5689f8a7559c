"""Issue 23, point 4: every figure `synthesize --compare` prints is the figure of the printed
table, checked here by an independent computation: every corner enumerated (3 tolerances,
8 corners), the full model by the chain's own forward kinematics, the volumes from the
printed texts, the contributions by their definition.  A mutated row (a worst nonlinear value
returned as the linear one, a volume of the unrounded box) fails this test."""

import itertools
import json
import re

import numpy as np
import pytest
from inputs import DH_STUDY, write

from mechtol.cli import main
from mechtol.study import load_study
from mechtol.units import parse_quantity

STUDY = DH_STUDY.replace('[sweep]', '[synthesis]\ncompare = ["exact", "caro-modified", '
                         '"sufficient", "zhu"]\n\n[sweep]')  # fmt: skip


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
