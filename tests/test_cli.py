"""The CLI, tested in-process through ``main([...])``."""

import json

from mechtol.cli import main
from mechtol.reproduction import STATUSES


def test_cases_lists_every_case(capsys):
    assert main(["cases"]) == 0
    out = capsys.readouterr().out
    for name in ("damper", "2r", "3r", "par2"):
        assert name in out


def test_unknown_case_is_a_clear_error_without_traceback(capsys):
    assert main(["reproduce", "puma560"]) == 2
    err = capsys.readouterr().err
    assert "unknown case 'puma560'" in err and "damper, 2r, 3r, par2" in err
    assert "Traceback" not in err


def test_bad_option_is_a_usage_error(capsys):
    assert main(["reproduce", "--bogus"]) == 2
    assert "unrecognized arguments" in capsys.readouterr().err


def test_reproduce_prints_the_table_and_writes_figures(tmp_path, capsys):
    assert main(["reproduce", "damper", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "M_max" in out and "2.533" in out and "match" in out
    for name in ("damper_ri1.png", "damper_ri2.png", "damper_ellipses.png"):
        assert (tmp_path / name).stat().st_size > 10_000


def test_reproduce_json_has_the_documented_keys(tmp_path, capsys):
    assert main(["reproduce", "damper", "2r", "--json", "--out", str(tmp_path)]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [c["name"] for c in doc["cases"]] == ["damper", "2r"]
    keys = {"quantity", "paper", "mechtol", "unit", "status", "note", "source", "value"}
    for case in doc["cases"]:
        assert {"name", "title", "reference", "rows", "figures"} <= set(case)
        for r in case["rows"]:
            assert set(r) == keys and r["status"] in STATUSES
            if r["status"] in ("differs", "explained"):
                assert r["note"], r  # every difference carries its reason
    assert (tmp_path / "2r_ri2_isocontours.png").exists()


def test_an_unexpected_failure_is_one_line_not_a_traceback(monkeypatch, capsys):
    from mechtol.cases import damper

    def boom():
        raise ZeroDivisionError("boom")

    monkeypatch.setattr(damper, "reproduce", boom)
    assert main(["reproduce", "damper", "--no-figures"]) == 3
    err = capsys.readouterr().err
    assert "internal error: ZeroDivisionError: boom" in err and "Traceback" not in err


def test_a_refused_input_exits_1_with_the_message(monkeypatch, capsys):
    from mechtol.cases import damper
    from mechtol.models import damper as make_damper

    monkeypatch.setattr(damper, "reproduce", lambda: make_damper(3.0))
    assert main(["reproduce", "damper", "--no-figures"]) == 1
    assert "M_max = 2.533" in capsys.readouterr().err


def test_out_that_is_a_file_fails_before_computing(tmp_path, capsys):
    target = tmp_path / "file.txt"
    target.write_text("x")
    assert main(["reproduce", "damper", "--out", str(target)]) == 1
    assert "is not a folder" in capsys.readouterr().err


def test_repeated_case_names_run_once(tmp_path, capsys):
    assert main(["reproduce", "damper", "DAMPER", "--json", "--no-figures"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [c["name"] for c in doc["cases"]] == ["damper"]


def test_json_never_contains_nan():
    from mechtol.cli.reproduce import json_safe as _json_safe

    doc = _json_safe({"a": float("nan"), "b": [1.0, float("inf")], "c": {"d": 2.0}})
    assert doc == {"a": None, "b": [1.0, None], "c": {"d": 2.0}}
    json.dumps(doc, allow_nan=False)


def test_help_and_usage_errors_start_without_numpy_or_rich():
    """`mechtol --help` and a usage error read only argparse (issue 16: start-up)."""
    import subprocess
    import sys

    code = ("import sys, contextlib, io\nfrom mechtol.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    assert main(['--help']) == 0 and main(['synthesize', '--help']) == 0\n"
            "with contextlib.redirect_stderr(io.StringIO()):\n"
            "    assert main(['certify']) == 2\n"
            "heavy = [m for m in ('numpy', 'rich', 'scipy') if m in sys.modules]\n"
            "assert not heavy, heavy\n")  # fmt: skip
    subprocess.run([sys.executable, "-c", code], check=True)


def test_cases_and_an_unknown_case_start_without_numpy():
    """`mechtol cases` reads the catalogue, not the case modules (issue 16: start-up); an
    unknown case is refused before any is imported.  The catalogue is each module's own."""
    import subprocess
    import sys

    code = ("import sys, contextlib, io\nfrom mechtol.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()) as out:\n"
            "    assert main(['cases']) == 0\n"
            "assert 'PAR2 parallel robot' in out.getvalue()\n"
            "with contextlib.redirect_stderr(io.StringIO()):\n"
            "    assert main(['reproduce', 'puma', '--no-figures']) == 2\n"
            "heavy = [m for m in ('numpy', 'scipy') if m in sys.modules]\n"
            "assert not heavy, heavy\n")  # fmt: skip
    subprocess.run([sys.executable, "-c", code], check=True)
    from mechtol.cases import CASES
    from mechtol.cases.catalog import CATALOG

    for c in CATALOG:
        mod = CASES[c.name]
        assert (mod.NAME, mod.TITLE, mod.REFERENCE, mod.COST) == (c.name, c.title, c.reference,
                                                                  c.cost)  # fmt: skip


def test_several_cases_at_once_report_a_library_error_as_the_serial_run_does(monkeypatch, capsys):
    """The cases run in forked processes: an error whose class cannot be unpickled (several
    arguments) still ends in its one line and exit 1, and a bug in exit 3, as in one process."""
    from mechtol.cases import damper, planar2r
    from mechtol.errors import SolverError

    def fails():
        raise SolverError("the solver", "infeasible", "try again")

    def boom():
        raise ZeroDivisionError("boom")

    monkeypatch.setattr("os.cpu_count", lambda: 2)
    monkeypatch.setattr(planar2r, "reproduce", damper.reproduce)  # a quick case beside it
    monkeypatch.setattr(damper, "reproduce", fails)
    assert main(["reproduce", "damper", "2r", "--no-figures"]) == 1
    err = capsys.readouterr().err
    assert "error: the solver ended with status 'infeasible'; try again" in err
    monkeypatch.setattr(damper, "reproduce", boom)
    assert main(["reproduce", "2r", "damper", "--no-figures"]) == 3
    assert "ZeroDivisionError: boom" in capsys.readouterr().err
