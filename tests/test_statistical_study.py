"""Statistical tolerancing of a study (mechtol.study.statistical): the UR5 example, 18
joint-origin tolerances at 10 target points.  Expected values are properties or independent
computations (Monte Carlo with exact intervals), never outputs of the code under test."""

import json
from pathlib import Path

import numpy as np
import pytest

from mechtol.errors import InputError
from mechtol.study import load_study
from mechtol.study.statistical import (
    StatisticalSettings,
    parse_reject_rate,
    pose_monte_carlo,
    statistical_synthesis,
    statistical_validation,
)

UR5 = Path(__file__).resolve().parents[1] / "examples" / "ur5_urdf.toml"


@pytest.fixture(scope="module")
def result():
    study = load_study(UR5)
    return statistical_synthesis(study, StatisticalSettings("1000 ppm", "normal", k=3),
                                 samples=20_000, check_poses=2)  # fmt: skip


def test_table_meets_the_target_and_beats_the_worst_case(result):
    """Property: certified ≤ 1000 ppm at every pose, inside the study's bounds, and larger
    than the worst-case table in geometric mean."""
    t = result.table
    assert t.met and t.rate.worst_rate <= 1e-3
    assert result.gain > 1.0 and result.gains.shape == t.tolerances.shape
    st = result.study
    assert np.all(t.tolerances >= st.minimum) and np.all(t.tolerances <= st.maximum)


def test_full_model_monte_carlo_brackets_the_rate(result):
    """Independent computation: the full-model rate at the worst poses (20,000 samples,
    99.9 % Clopper–Pearson) is consistent with the certified linear rate (the UR5's joint
    origins act nearly linearly at 1e-5 m)."""
    from mechtol.tolerancing.statistical import clopper_pearson

    mc = result.monte_carlo
    idx = [result.problem.poses.labels.index(p) for p in mc.poses]
    for bad, i in zip(mc.rejects, idx):
        lo, hi = clopper_pearson(bad, mc.samples, level=0.999)
        assert lo <= result.table.rate.rates[i] * 1.2 and result.table.rate.rates[i] <= hi * 1.2


def test_json_and_validation(result):
    data = json.loads(json.dumps(result.to_dict()))
    assert data["rate"]["worst_rate"] <= 1e-3 and data["gain_geometric_mean"] > 1
    v = statistical_validation(result.study, result.table.tolerances,
                               StatisticalSettings("1000 ppm"))  # fmt: skip
    assert v.passed
    np.testing.assert_allclose(v.rate.rates, result.table.rate.rates, rtol=1e-9)
    assert json.loads(json.dumps(v.to_dict()))["worst_cpk"] > 1.0  # 1000 ppm ↔ Cp 1.10
    twice = statistical_validation(result.study, result.table.tolerances * 2,
                                   StatisticalSettings("1000 ppm"))  # fmt: skip
    assert twice.passed is False


def test_linear_pose_monte_carlo_agrees_with_the_exact_rate(result):
    """Independent computation: the linear-model Monte Carlo at the worst pose (200,000
    samples) has the exact rate inside its 99.9 % Clopper–Pearson interval."""
    from mechtol.tolerancing.statistical import ErrorDistribution, clopper_pearson

    i = int(np.argmax(result.table.rate.rates))
    mc = pose_monte_carlo(result.problem, result.table.tolerances, ErrorDistribution(), [i],
                          samples=200_000, model="linear", rng=5)  # fmt: skip
    lo, hi = clopper_pearson(mc.rejects[0], mc.samples, level=0.999)
    assert lo <= result.table.rate.rates[i] and result.table.rate.lower[i] <= hi


def test_k_by_pattern_later_overrides_earlier():
    names = ["joint2.x", "joint2.roll", "joint3.x"]
    d = StatisticalSettings(k={"*": 3, "*.roll": 2}).distribution_for(names)
    assert d.k_values(names).tolist() == [3.0, 2.0, 3.0]
    with pytest.raises(InputError, match="matches no"):
        StatisticalSettings(k={"nothing*": 2}).distribution_for(names)


@pytest.mark.parametrize(("text", "value"), [("1000 ppm", 1e-3), ("0.27 %", 2.7e-3),
                                             ("3.4 ppm", 3.4e-6), ("1e-6", 1e-6), (0.01, 0.01)])
def test_parse_reject_rate(text, value):
    assert parse_reject_rate(text) == pytest.approx(value, rel=1e-12)


@pytest.mark.parametrize("bad", ["0 ppm", "100 %", "a lot", "-3 ppm", True])
def test_bad_rates_are_one_line(bad):
    with pytest.raises(InputError) as err:
        parse_reject_rate(bad)
    assert "\n" not in str(err.value)
