"""Issued tables: bounds always hold, drawing steps, ISO 286 grades, the table as a
file, study-file terms, joint offsets, the Panda in the catalogue."""

import csv
import math
import tomllib
from itertools import product
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mechtol import ToleranceProblem, synthesize_tolerances
from mechtol.cli import main
from mechtol.errors import InputError, MechtolError
from mechtol.kinematics.mechanism import ChainMechanism
from mechtol.kinematics.robots import robot
from mechtol.kinematics.urdf import read_urdf
from mechtol.model import Poses
from mechtol.study import load_study
from mechtol.study.spec import SpecError
from mechtol.study.workflow import analyze, read_tolerances, synthesize
from mechtol.tolerancing.cost import CostModel
from mechtol.tolerancing.rounding import (
    ISO286_GRADES,
    ISO286_MULTIPLIERS,
    ISO286_SIZES,
    Step,
    iso286_factor,
    iso286_tolerance,
    issue_table,
)
from mechtol.units import parse_quantity

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


# ---------------------------------------------------------------- point 1: bounds always hold
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 10_000),
    method=st.sampled_from(["exact", "sufficient", "caro-modified", "brahmia"]),
    objective=st.sampled_from(["volume", "weighted", "cost"]),
    tight=st.floats(0.05, 2.0),
)
def test_every_issued_tolerance_lies_in_its_bounds(seed, method, objective, tight):
    """Property: every method's box lies in [minimum, maximum], exactly, for random problems."""
    rng = np.random.default_rng(seed)
    k, n, l = rng.integers(1, 4), rng.integers(2, 4), rng.integers(2, 5)
    J = rng.standard_normal((k, n, l)) * 10.0 ** rng.uniform(-2, 2, l)
    problem = ToleranceProblem.of(J, 1.0)
    share = 1.0 / (l * np.linalg.norm(J, axis=1).max(axis=0))  # the sufficient box's scale
    lo = share * rng.uniform(0, 0.5, l)
    hi = lo + share * tight * rng.uniform(0.0, 1.0, l)  # often below the unbounded optimum
    kw: dict = {"minimum": lo, "maximum": hi}
    if method == "exact" and objective == "weighted":
        kw["weights"] = rng.uniform(0.5, 2.0, l)
    if method == "exact" and objective == "cost":
        kw["cost"] = CostModel("reciprocal", 0.0, 1.0)
    if method == "brahmia":
        kw["options"] = {"reduce": ("x1",), "K1": 0.9}
    try:
        box = synthesize_tolerances(problem, method=method, **kw)
    except MechtolError:  # a heuristic that refuses its input (K1 below a minimum, ...)
        assert method != "exact" and method != "sufficient"
        return
    d = box.tolerances
    assert np.all(d >= lo) and np.all(d <= hi), (d, lo, hi)
    if method in ("exact", "sufficient"):  # the certified methods stay within C as well
        assert box.worst_error <= 1 + 1e-9


def _puma(poses: int, seed: int, names=("a2", "a3", "d3", "d4", "alpha1", "alpha2", "alpha3")):
    chain = robot("puma560")
    q = np.random.default_rng(seed).uniform(chain.limits[:, 0], chain.limits[:, 1], (poses, 6))
    return chain, ChainMechanism(chain, {n: n for n in names}, Poses(q))


def _independent_worst(chain, mech, d) -> float:
    """Largest full-model tool error over all 2^l corners, evaluated by forward kinematics
    (no mechtol validation code)."""
    names = list(mech.variables_map)
    q = mech.poses.values
    E0 = chain.forward(q)
    worst = 0.0
    for s in product((-1.0, 1.0), repeat=len(names)):
        params = {n: chain.parameter(n) + si * di for n, si, di in zip(names, s, d)}
        worst = max(worst, float(np.linalg.norm(chain.forward(q, params) - E0, axis=1).max()))
    return worst


# ---------------------------------------------------------------- point 2: steps, rounding
@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 1000),
    C_um=st.floats(20.0, 500.0),  # every tolerance is then above one step
    length_step=st.sampled_from([None, "0.1 um", "0.5 um", "1 um", "0.0003 mm"]),
    angle_step=st.sampled_from([None, "0.5 arcsec", "0.2 arcsec", "0.001 mrad"]),
    minimum_um=st.floats(0.0, 1.0),
)
def test_every_issued_table_passes_an_independent_check(
    seed, C_um, length_step, angle_step, minimum_um
):
    """Property: an issued table is made of its printed texts (read back exactly), every value
    is a whole multiple of its step (or has 3 significant digits), lies in its bounds, and
    passes the full model at all 2^l corners evaluated independently."""
    chain, mech = _puma(3, seed)
    C = C_um * 1e-6
    problem = ToleranceProblem.of(mech, C)
    names = problem.names
    lo = np.array([minimum_um * 1e-6 * (C_um / 50) if not chain.is_angle(n) else 0.0
                   for n in names])  # fmt: skip
    box = synthesize_tolerances(problem, minimum=lo)
    units = ["arcsec" if chain.is_angle(n) else "um" for n in names]
    steps = [Step("multiple", text=(angle_step if chain.is_angle(n) else length_step))
             if (angle_step if chain.is_angle(n) else length_step) else None
             for n in names]  # fmt: skip
    t = issue_table(problem, box, steps=steps, units=units, minimum=lo)
    assert t.passed
    # rounded down, except a value raised to the smallest drawable value above its minimum
    raised = t.tolerances > box.tolerances * (1 + 1e-12)
    assert np.all(t.tolerances >= lo) and np.all(box.tolerances[raised] < lo[raised] * 1.01)
    for text, si, step, unit in zip(t.texts, t.tolerances, steps, units):
        assert parse_quantity(text, "angle" if unit == "arcsec" else "length") == si
        number = text.split()[0]
        if step is None:
            assert len(number.replace(".", "").lstrip("0")) <= 3
        else:
            q = parse_quantity(step.text, "angle" if unit == "arcsec" else "length")
            assert abs(si / q - round(si / q)) < 1e-6
    assert _independent_worst(chain, mech, t.tolerances) <= C * (1 + 1e-9)


def test_iso286_table_follows_the_standard_tolerance_factor():
    # ISO 286-1:2010 Table 1, range 18-30 mm: IT6 = 13, IT7 = 21, IT8 = 33, IT11 = 130 µm;
    # range 400-500 mm: IT7 = 63 µm; range 2500-3150 mm: IT18 = 33000 µm
    assert [iso286_tolerance(g, 25.0) for g in (6, 7, 8, 11)] == [13, 21, 33, 130]
    assert iso286_tolerance(7, 431.8) == 63 and iso286_tolerance(18, 3000.0) == 33000
    assert iso286_tolerance(7, 30.0) == 21 and iso286_tolerance(7, 30.001) == 25  # "up to incl."
    # the tabulated values are ITn = k_n i rounded by the standard's rules (ISO 286-1 Annex
    # A notes the system has discontinuities); above 3 mm they stay within 10 % of k_n i
    for upper in ISO286_SIZES[1:]:
        i = iso286_factor(upper)
        for g, k in zip(ISO286_GRADES, ISO286_MULTIPLIERS):
            assert iso286_tolerance(g, upper) == pytest.approx(k * i, rel=0.10)
    with pytest.raises(InputError, match="3150"):
        iso286_tolerance(7, 3200.0)


def test_it_steps_snap_lengths_down_to_the_largest_grade():
    chain, mech = _puma(3, 0, names=("a2", "a3", "d3", "d4"))
    problem = ToleranceProblem.of(mech, 1e-3)  # 1 mm: tolerances of some 100 µm
    box = synthesize_tolerances(problem)
    t = issue_table(problem, box, steps=[Step("IT")] * 4, units=["um"] * 4)
    assert t.passed
    for name, g, si, d in zip(t.names, t.grades, t.tolerances, box.tolerances):
        size = abs(chain.parameter(name)) * 1e3
        n = int(g[2:])
        assert si == pytest.approx(iso286_tolerance(n, size) / 2 * 1e-6, rel=1e-12)  # js zone
        assert si <= d and (n == 18 or iso286_tolerance(n + 1, size) / 2 * 1e-6 > d)
    with pytest.raises(InputError, match="IT5/2"):  # 10 µm: below IT5/2 for 431.8 mm
        issue_table(ToleranceProblem.of(mech, 10e-6), synthesize_tolerances(mech, 10e-6),
                    steps=[Step("IT")] * 4, units=["um"] * 4)  # fmt: skip


def test_rounding_that_breaks_the_full_model_steps_down_the_largest_contributor():
    # angular tolerances have a second-order full-model excess: the box at C fails the full
    # model by a little; the issued table steps down tolerances (not a uniform scaling)
    chain, mech = _puma(4, 3, names=("alpha1", "alpha2", "alpha3", "a2"))
    problem = ToleranceProblem.of(mech, 2e-3)
    box = synthesize_tolerances(problem)
    from mechtol.tolerancing.validation import validate_box

    assert not validate_box(problem, box).passed  # the linear optimum exceeds C, full model
    t = issue_table(problem, box, units=["arcsec", "arcsec", "arcsec", "um"],
                    steps=[Step("multiple", text="0.001 arcsec")] * 3 + [None])  # fmt: skip
    assert t.passed and t.stepped_down
    assert _independent_worst(chain, mech, t.tolerances) <= 2e-3 * (1 + 1e-9)
    untouched = [i for i, n in enumerate(t.names) if n not in t.stepped_down]
    assert untouched  # only the tolerances that matter most were stepped down


# ---------------------------------------------------------------- point 3: the table as a file
@pytest.mark.parametrize(
    "example",
    ["puma560_dh.toml", "puma560_pose.toml", "puma560_region.toml", "puma560_statistical.toml",
     "ur5_urdf.toml", "panda_urdf.toml"],
)
def test_synthesize_output_then_validate_passes_for_every_example(example, tmp_path, capsys):
    spec = EXAMPLES / example
    out = tmp_path / "table.toml"
    assert main(["synthesize", str(spec), "--output", str(out), "--quiet"]) == 0
    capsys.readouterr()
    assert main(["validate", str(spec), "--tolerances", str(out), "--samples", "300",
                 "--quiet"]) == 0  # fmt: skip
    study = load_study(spec)
    table = read_tolerances(study, out)
    texts = tomllib.loads(out.read_text())["tolerances"]
    lo = study.minimum if study.minimum is not None else np.zeros(len(table))
    hi = study.maximum if study.maximum is not None else np.full(len(table), np.inf)
    assert np.all(table >= lo) and np.all(table <= hi)  # a 7-joint URDF arm with maxima, too
    for name, v, step in zip(study.variables, table, study.steps or [None] * len(table)):
        text = texts[name] if name in texts else texts[name.split(".")[0]][name.split(".")[1]]
        if step is None:
            assert len(text.split()[0].replace(".", "").lstrip("0")) <= 3
        else:
            q = parse_quantity(step.text, "angle" if study.is_angle(name) else "length")
            assert abs(v / q - round(v / q)) < 1e-6, (name, text, step.text)


def test_the_csv_table_has_name_nominal_tolerance_unit_contribution(tmp_path, capsys):
    out = tmp_path / "table.csv"
    assert main(["synthesize", str(EXAMPLES / "ur5_urdf.toml"), "--output", str(out),
                 "--quiet"]) == 0  # fmt: skip
    rows = list(csv.DictReader(out.open()))
    study = load_study(EXAMPLES / "ur5_urdf.toml")
    assert [r["name"] for r in rows] == list(study.variables)
    assert sum(float(r["contribution_percent"]) for r in rows) == pytest.approx(100, abs=0.1)
    for r, x in zip(rows, study.mechanism.variables):
        kind = "angle" if study.is_angle(r["name"]) else "length"
        # nominals as a drawing gives them (mm, deg), tolerances in the report's units
        assert r["nominal unit"] == ("deg" if kind == "angle" else "mm")
        assert r["unit"] == ("arcsec" if kind == "angle" else "um")
        nominal = parse_quantity(f"{r['nominal']} {r['nominal unit']}", kind)
        assert nominal == pytest.approx(x.nominal, rel=1e-9, abs=1e-15)
        assert parse_quantity(f"{r['tolerance']} {r['unit']}", kind) > 0
    assert main(["synthesize", str(EXAMPLES / "ur5_urdf.toml"), "--output",
                 str(tmp_path / "t.json"), "--quiet"]) == 1  # fmt: skip
    assert "unknown format '.json'; use .toml, .csv" in capsys.readouterr().err


# ---------------------------------------------------------------- point 4: study-file terms
_SPEC = """
[mechanism]
robot = "puma560"

[tolerances]
vary = {vary}
{extra}

[poses]
joints = [[0, 45, -90, 0, 30, 0], [30, 10, -60, 20, 50, 10], [-40, 80, -120, 10, -30, 5]]

[accuracy]
{accuracy}
"""


def _study(tmp_path, vary='["a2", "a3", "d3", "d4"]', extra="", accuracy='bound = "50 um"'):
    f = tmp_path / "s.toml"
    f.write_text(_SPEC.format(vary=vary, extra=extra, accuracy=accuracy))
    return f


def test_vary_excludes_and_fixed_values_are_issued_as_given(tmp_path):
    f = _study(tmp_path, vary='["a?", "d3", "d4", "!a1", "!a[4-6]"]',
               extra='fixed = { a3 = "4 um" }')  # fmt: skip
    study = load_study(f)
    assert study.variables == ("a2", "a3", "d3", "d4")
    r = synthesize(study)
    i = study.variables.index("a3")
    assert r.issued.texts[i] == "4 um" and r.tolerances[i] == parse_quantity("4 um")
    assert r.validation.passed
    with pytest.raises(SpecError, match=r"s.toml:6: tolerances.vary: '!theta1' matches no"):
        load_study(_study(tmp_path, vary='["a2", "!theta1"]'))


def test_a_number_without_a_unit_is_refused_with_its_line(tmp_path):
    with pytest.raises(SpecError, match=r"s.toml:13: accuracy.bound: 50 has no unit"):
        load_study(_study(tmp_path, accuracy="bound = 50"))
    with pytest.raises(SpecError, match=r"s.toml:7: tolerances.minimum for a2 \(length\): 2 has"):
        load_study(_study(tmp_path, extra="minimum = 2"))
    with pytest.raises(SpecError, match=r"tolerances.step for a2 \(length\): 0.1 has no unit"):
        load_study(_study(tmp_path, extra="step = 0.1"))
    assert load_study(_study(tmp_path, extra="minimum = 0")).minimum.tolist() == [0.0] * 4


@pytest.mark.filterwarnings("ignore:.*singular pose")  # theta6's column is zero: rank 1
def test_no_effect_parameters_are_named_in_study_file_terms(tmp_path):
    # theta6 turns the PUMA's last joint about the axis through the wrist centre (no tool):
    # the tool point does not move, so its tolerance is unbounded
    study = load_study(_study(tmp_path, vary='["a2", "theta6"]'))
    assert analyze(study).no_effect == ("theta6",)
    with pytest.raises(SpecError) as err:
        synthesize(study)
    msg = str(err.value)
    assert "s.toml:6: tolerances.vary: theta6 has no effect" in msg and '"!theta6"' in msg
    assert "maximum={" not in msg and "tolerances.maximum" in msg
    capped = load_study(_study(tmp_path, vary='["a2", "theta6"]',
                               extra='maximum = { theta6 = "30 arcsec" }'))  # fmt: skip
    r = synthesize(capped)
    assert r.validation.passed and r.tolerances[1] <= parse_quantity("30 arcsec", "angle")


def test_per_axis_accuracy_from_the_study_file(tmp_path):
    f = _study(tmp_path, accuracy='per_axis = ["50 um", "50 um", "10 um"]')
    study = load_study(f)
    r = synthesize(study)
    assert r.validation.passed
    J = r.sensitivity.jacobians  # (k, 3, l): the z row must stay within 10 um at every pose
    worst = (np.abs(J) @ r.tolerances).max(axis=0)  # Σ_j |J_ij| Δ_j: exact per-axis worst case
    assert worst[2] <= 10e-6 * (1 + 1e-9) and worst[:2].max() <= 50e-6 * (1 + 1e-9)
    assert worst[2] > 0.99 * 10e-6  # the tight axis binds
    weighted = load_study(_study(tmp_path, accuracy='bound = "50 um"\nweights = [1, 1, 5]'))
    assert weighted.accuracy.weights.tolist() == [1, 1, 5]
    with pytest.raises(SpecError, match="accuracy: give exactly one of bound"):
        load_study(_study(tmp_path, accuracy='bound = "1 um"\nper_axis = ["1 um"]'))


# ---------------------------------------------------------------- point 6: joint offsets
def test_urdf_joint_offsets_are_tolerance_variables():
    chain = read_urdf(EXAMPLES / "panda.urdf", tip="panda_link8")
    q = np.random.default_rng(2).uniform(chain.limits[:, 0], chain.limits[:, 1], (20, 7))
    names = [f"panda_joint{i}.offset" for i in range(1, 8)]
    assert all(chain.parameter(n) == 0.0 for n in names)
    # Property: an offset adds to its joint value, so its column is the joint's column
    Jp = chain.parameter_jacobian(q, names)
    Jq = chain.kinematic_jacobian(q)
    assert np.allclose(Jp[:, :3], Jq[:, :3], atol=1e-12)
    shifted = chain.forward(q, {"panda_joint3.offset": 0.1})
    assert np.allclose(shifted, chain.forward(q + np.eye(7)[2] * 0.1), atol=1e-12)


# ---------------------------------------------------------------- point 9: the Panda
def test_the_catalogue_panda_equals_the_example_urdf():
    cat, urdf = robot("panda"), read_urdf(EXAMPLES / "panda.urdf", tip="panda_link8")
    assert np.array_equal(cat.limits, urdf.limits)
    q = np.random.default_rng(7).uniform(cat.limits[:, 0], cat.limits[:, 1], (500, 7))
    (pa, Ra), (pb, Rb) = cat.pose(q), urdf.pose(q)
    assert np.abs(pa - pb).max() < 1e-12 and np.abs(Ra - Rb).max() < 1e-12
    # closed form from Franka's table at q = 0: x = a4 + a5 + a7 = 0.0825 - 0.0825 + 0.088 m,
    # z = d1 + d3 + d5 - d_flange (joint 7's z axis points down)
    p0, _ = cat.pose(np.zeros((1, 7)))
    assert p0[0] == pytest.approx([0.088, 0.0, 0.333 + 0.316 + 0.384 - 0.107], abs=1e-12)
    assert math.isclose(cat.parameter("r1"), 0.333)


# ---------------------------------------------------------------- point 8: honest intervals
def test_no_reject_prints_an_upper_bound_in_ppm_not_zero_percent():
    from types import SimpleNamespace

    from mechtol.cli.texts import reject_text
    from mechtol.tolerancing.validation import _wilson

    n, z = 100_000, 1.959964
    lo, hi = _wilson(0, n)
    assert lo == 0 and hi == pytest.approx(z**2 / (n + z**2), rel=1e-9)  # Wilson, 0 of n
    text = reject_text(SimpleNamespace(samples=n, reject_rate=0.0, reject_interval=(lo, hi)))
    assert text == "0 of 100000 (95 % upper bound 38.4 ppm)"
    few = reject_text(SimpleNamespace(samples=n, reject_rate=3 / n, reject_interval=_wilson(3, n)))
    assert few.startswith("30 ppm [")


def test_the_api_takes_steps_by_name_like_the_study_file():
    from mechtol.models import planar_2r

    arm = planar_2r(5.61, 3.97, [(1, 5), (2, 7), (3, 7), (4, 6)])  # Caro 2005, sec. 5.1
    problem = ToleranceProblem.of(arm, 10e-6)
    box = synthesize_tolerances(problem)
    t = issue_table(problem, box, step={"*": "0.5 um", "l2": "0.2um"}, units=["um", "um"])
    # Property: the largest multiples of each step at or below the box
    k = np.floor(box.tolerances / np.array([0.5e-6, 0.2e-6]))
    assert t.texts == (f"{k[0] * 0.5:g} um", f"{k[1] * 0.2:.1f} um") and t.passed
    with pytest.raises(InputError, match="matches no variable"):
        issue_table(problem, box, step={"l3": "1 um"})
