"""Study-file sections for the region of poses and the statistical target: read into SI,
refused with file:line: key."""

import numpy as np
import pytest

from mechtol.study import load_study
from mechtol.study.spec import SpecError
from mechtol.study.statistical import parse_reject_rate

STUDY = '''name = "region"
[mechanism]
robot = "puma560"
[tolerances]
vary = ["a2", "d4"]
[poses]
region = { ranges = [[0, 0], [-30, 30], [-60, 0], [0, 0], [-20, 20], [0, 0]], count = 12 }
[accuracy]
bound = "50 um"
[synthesis.statistical]
reject_rate = "1000 ppm"
k = { "*" = 3, "a2" = 4 }
'''


def _load(tmp_path, text=STUDY):
    p = tmp_path / "s.toml"
    p.write_text(text)
    return load_study(p), p


def test_region_and_statistical_sections_are_read_in_si(tmp_path):
    study, _ = _load(tmp_path)
    assert study.region[1] == pytest.approx(np.radians([-30, 30]))
    assert np.all(study.region[0] == 0)  # lo = hi fixes joint 1
    Q = study.mechanism.poses.values
    assert Q.shape == (12, 6)
    assert np.all((Q >= study.region[:, 0]) & (Q <= study.region[:, 1]))
    st = study.statistical
    assert st.reject_rate == pytest.approx(1e-3) and st.distribution == "normal"
    assert st.distribution_for(study.variables).k == {"a2": 4.0, "d4": 3.0}


@pytest.mark.parametrize(("text", "rate"), [("1000 ppm", 1e-3), ("3.4 ppm", 3.4e-6),
                                            ("0.27 %", 2.7e-3), ("10 ppb", 1e-8)])  # fmt: skip
def test_rates_are_read_with_their_unit(text, rate):
    assert parse_reject_rate(text) == pytest.approx(rate)


@pytest.mark.parametrize(
    ("old", "new", "line", "message"),
    [
        ('"1000 ppm"', "0.001", 11, "has no unit"),
        ('"1000 ppm"', '"150 %"', 11, "strictly between 0 and 1"),
        ('"a2" = 4', '"b*" = 4', 12, "matches no varying parameter"),
        ("[-30, 30], [-60, 0]", "[-30, 30]", 7, "5 rows for the 6 joints"),
        ("[-20, 20]", "[-200, 20]", 7,  # joint and row both 1-based (issue 30)
         r"\[-200, 20\] for joint 5 \(row 5\) leaves its limits \[-100, 100\]"),
    ],
)
def test_bad_sections_are_refused_with_their_line(tmp_path, old, new, line, message):
    with pytest.raises(SpecError, match=message) as e:
        _load(tmp_path, STUDY.replace(old, new))
    assert str(e.value).startswith(f"{tmp_path / 's.toml'}:{line}:")
