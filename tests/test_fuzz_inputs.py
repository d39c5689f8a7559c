"""Issue 14, generative: mutated study files and URDFs never crash mechtol.

Property: whatever a valid study file or URDF is mutated into (types, units, numbers, names
with markup/TeX/HTML, structure), ``mechtol analyze | synthesize`` exits 0, 1, 2 or 4, never
with a traceback, and a refusal is one line on stderr.
"""

import json
import tomllib

import pytest
from fuzzing import mutated_study, mutated_urdf, to_toml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from inputs import DH_STUDY, TINY_URDF, URDF_STUDY, write

from mechtol.cli import main


def _check(capsys, code: int) -> None:
    _, err = capsys.readouterr()
    assert code in (0, 1, 2, 4), err
    assert "Traceback" not in err and "internal error" not in err
    if code in (1, 2):
        assert err.count("\n") == 1 and err.startswith("mechtol: error: "), err


FUZZ = settings(max_examples=60, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture])  # fmt: skip


@FUZZ
@given(case=mutated_study(), command=st.sampled_from(["analyze", "analyze", "synthesize"]))
def test_mutated_study_files_are_refused_cleanly(tmp_path, capsys, case, command):
    base, doc = case
    path = write(tmp_path, to_toml(doc), TINY_URDF if base == "urdf" else None)
    _check(capsys, main([command, str(path), "--quiet"]))


@settings(max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])  # fmt: skip
@given(urdf=mutated_urdf())
def test_mutated_urdfs_are_refused_cleanly(tmp_path, capsys, urdf):
    path = write(tmp_path, URDF_STUDY, urdf)
    _check(capsys, main(["analyze", str(path), "--quiet"]))


def test_the_serializer_round_trips_the_valid_studies():
    for text in (DH_STUDY, URDF_STUDY):
        doc = tomllib.loads(text)
        assert tomllib.loads(to_toml(doc)) == doc


@pytest.mark.parametrize("text", [DH_STUDY, URDF_STUDY])
def test_the_unmutated_studies_pass(tmp_path, capsys, text):
    path = write(tmp_path, text, TINY_URDF)
    assert main(["synthesize", str(path), "--quiet", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["passed"] and len(doc["tolerances"]) == 3
