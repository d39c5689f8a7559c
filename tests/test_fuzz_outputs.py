"""Issue 30, point 6, generative: study files, tolerance files and output paths.

Property: whatever the study (valid or mutated), the tolerance file (values with and without
units, huge, signed, missing or extra names, TOML or CSV) and the output path (the study
itself through another name or a link, a file mechtol did not write, a link, a FIFO, a folder,
its own earlier output, a new file), ``synthesize --output`` and ``validate --tolerances``
exit 0, 1, 2 or 4; an error is one line on stderr; no input and no file mechtol did not
write changes; a failed run leaves no new file behind.
"""

import hashlib
import os
import tempfile
from pathlib import Path

from fuzzing import mutated_study, to_toml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from inputs import DH_STUDY, TINY_URDF, write

from mechtol.cli import main

TOLERANCE_VALUES = ["5 um", "±5 um", "0 um", "5", "0.001", "-5 um", "1e300 um", "1e400 um",
                    "5 arcsec", "nan um", "", "5 parsec", "+/-2 um"]  # fmt: skip
OUTPUTS = ["new.toml", "new.csv", "study.toml", "./sub/../study.toml", "hard.toml",
           "to-study.toml", "foreign.toml", "to-foreign.toml", "dangling.toml", "dir.toml",
           "fifo.toml", "own.toml", "new.json", "missing/new.toml"]  # fmt: skip


@st.composite
def tolerance_file(draw) -> tuple[str, str]:
    names = ["a1", "a2", "a3", *draw(st.lists(st.sampled_from(["a9", "tool.z", "a1"]),
                                              max_size=1))]  # fmt: skip
    names = [n for n in names if draw(st.integers(0, 9)) > 0]  # now and then one missing
    values = [draw(st.sampled_from(TOLERANCE_VALUES)) for _ in names]
    if draw(st.booleans()):
        rows = "".join(f"{n},0,{v.split(' ')[0]},{[*v.split(' '), ''][1]},,\n"
                       for n, v in zip(names, values))  # fmt: skip
        return "t.csv", "name,nominal,tolerance,unit,grade,contribution_percent\n" + rows
    return "t.toml", "[tolerances]\n" + "".join(f'"{n}" = "{v}"\n' for n, v in zip(names, values))


def _fixture(folder: Path, study: str) -> dict[Path, bytes]:
    """The study and the files around it that mechtol must leave alone; their bytes."""
    spec = write(folder, study, TINY_URDF)
    (folder / "sub").mkdir()
    os.link(spec, folder / "hard.toml")
    (folder / "to-study.toml").symlink_to(spec)
    (folder / "foreign.toml").write_text("# my notes\n")
    (folder / "to-foreign.toml").symlink_to(folder / "foreign.toml")
    (folder / "dangling.toml").symlink_to(folder / "nowhere" / "x.toml")
    (folder / "dir.toml").mkdir()
    os.mkfifo(folder / "fifo.toml")
    (folder / "own.toml").write_text('# issued tolerance table of "x"\n[tolerances]\n')
    return {p: p.read_bytes() for p in (spec, folder / "foreign.toml", folder / "tiny.urdf")}


def _listing(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


def _digest(files: dict[Path, bytes]) -> dict[Path, str]:
    return {p: hashlib.sha256(b).hexdigest() for p, b in files.items()}


@settings(max_examples=100, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])  # fmt: skip
@given(mutated=st.one_of(st.none(), mutated_study()), table=tolerance_file(),
       output=st.sampled_from(OUTPUTS), command=st.sampled_from(["synthesize", "validate"]),
       force=st.booleans())  # fmt: skip
def test_no_input_changes_and_failures_leave_nothing(capsys, mutated, table, output, command,
                                                     force):  # fmt: skip
    study = DH_STUDY if mutated is None or mutated[0] != "dh" else to_toml(mutated[1])
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        kept = _fixture(folder, study)
        name, text = table
        (folder / name).write_text(text)
        kept[folder / name] = text.encode()
        if force and output == "foreign.toml":  # what --force is for (never through a link)
            del kept[folder / "foreign.toml"]
        before = _listing(folder)
        argv = [command, str(folder / "study.toml"), "--quiet"]
        if command == "synthesize":
            argv += ["--output", str(folder / output)]
        else:
            argv += ["--tolerances", str(folder / name), "--samples", "100"]
        code = main(argv + (["--force"] if force else []))
        err = capsys.readouterr().err
        assert code in (0, 1, 2, 4), err
        assert "Traceback" not in err and "internal error" not in err, err
        if code in (1, 2):
            assert err.count("\n") == 1 and err.startswith("mechtol: error: "), err
        assert _digest({p: p.read_bytes() for p in kept}) == _digest(kept), err
        after = _listing(folder)
        assert not any(n.endswith(".mechtol-tmp") for n in after), after
        if code != 0 or command == "validate":
            assert after == before, (code, err, after - before)
        else:  # the table went where it was asked, and only there
            assert after - before <= {os.path.normpath(output)}, after - before
