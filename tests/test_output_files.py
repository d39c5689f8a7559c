"""Files mechtol writes (issue 30, point 2): never an input of the run, never a file mechtol
did not write unless --force, never through a link, never a FIFO or device, and nothing left
behind when the write fails or is interrupted."""

import os
import subprocess
import sys

import pytest
from inputs import DH_STUDY

from mechtol import _files
from mechtol.cli import main


@pytest.fixture
def study(tmp_path):
    spec = tmp_path / "study.toml"
    spec.write_text(DH_STUDY)
    return spec


def _run(capsys, *argv):
    code = main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.err


def _listing(folder):
    return sorted(p.name for p in folder.iterdir())


def _refused(capsys, study, target, *extra):
    before = study.read_bytes()
    code, err = _run(capsys, "synthesize", study, "--quiet", "--output", target, *extra)
    assert code == 1 and err.count("\n") == 1, err
    assert study.read_bytes() == before
    assert not any(n.endswith(".mechtol-tmp") for n in _listing(study.parent))
    return err


def test_the_study_itself_is_never_the_output(study, capsys):
    assert "is an input of this run" in _refused(capsys, study, study)
    assert "is an input" in _refused(capsys, study, study, "--force")
    (study.parent / "sub").mkdir()
    assert "is an input" in _refused(capsys, study, study.parent / "sub" / ".." / "study.toml")
    link = study.parent / "link.toml"
    link.symlink_to(study)
    assert "is an input" in _refused(capsys, study, link)
    hard = study.parent / "hard.toml"
    os.link(study, hard)  # the same file under another name: refused by its inode
    assert "is an input" in _refused(capsys, study, hard, "--force")


def test_a_file_mechtol_did_not_write_needs_force(study, capsys):
    notes = study.parent / "notes.toml"
    notes.write_text("my notes\n")
    assert "was not written by mechtol" in _refused(capsys, study, notes)
    assert notes.read_text() == "my notes\n"
    code, err = _run(capsys, "synthesize", study, "--quiet", "--output", notes, "--force")
    assert code == 0 and notes.read_text().startswith("# issued tolerance table of ")
    # its own file: replaced without --force, and the CSV as well
    for name in ("notes.toml", "t.csv", "t.csv"):
        code, err = _run(capsys, "synthesize", study, "--quiet", "--output", study.parent / name)
        assert code == 0, err
    assert _listing(study.parent) == ["notes.toml", "study.toml", "t.csv"]


def test_links_fifos_and_devices_are_never_opened(study, capsys, tmp_path):
    other = tmp_path / "other.toml"
    other.write_text("keep\n")
    link = tmp_path / "to-other.toml"
    link.symlink_to(other)
    assert "symbolic link" in _refused(capsys, study, link, "--force")
    assert other.read_text() == "keep\n"
    dangling = tmp_path / "dangling.toml"
    dangling.symlink_to(tmp_path / "elsewhere" / "x.toml")
    assert "symbolic link" in _refused(capsys, study, dangling, "--force")
    assert not (tmp_path / "elsewhere").exists()
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    assert "not a regular file" in _refused(capsys, study, fifo, "--force")
    (tmp_path / "dir.toml").mkdir()
    assert "is a folder" in _refused(capsys, study, tmp_path / "dir.toml")


def test_a_failed_write_leaves_nothing_behind(study, tmp_path):
    """``ulimit -f 0``: the write fails (EFBIG); no partial file, no temporary file."""
    code = (
        "import resource, sys\n"
        "resource.setrlimit(resource.RLIMIT_FSIZE, (0, resource.RLIM_INFINITY))\n"
        "from mechtol.cli import main\n"
        f"sys.exit(main(['synthesize', {str(study)!r}, '--quiet', '--output', "
        f"{str(tmp_path / 't.toml')!r}]))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 1 and out.stderr.count("\n") == 1, out.stderr
    assert "cannot write --output" in out.stderr
    assert _listing(tmp_path) == ["study.toml"]


def test_an_interrupted_write_leaves_the_old_file(tmp_path, monkeypatch):
    target = tmp_path / "t.toml"
    target.write_text("# issued tolerance table of \"old\"\n")

    def interrupted(*args):
        raise KeyboardInterrupt

    monkeypatch.setattr(_files.os, "replace", interrupted)
    with pytest.raises(KeyboardInterrupt):
        _files.write_atomic(target, "# issued tolerance table of \"new\"\n", "--output")
    assert _listing(tmp_path) == ["t.toml"] and "old" in target.read_text()


def test_figures_follow_the_same_rules(study, capsys, tmp_path):
    png = tmp_path / "sweep.png"
    png.write_bytes(b"\x89PNG not ours")
    code, err = _run(capsys, "sweep", study, "--quiet", "--plot", png)
    assert code == 1 and "was not written by mechtol" in err
    code, err = _run(capsys, "sweep", study, "--quiet", "--plot", png, "--force")
    assert code == 0 and _files.written_by_mechtol(png)
    code, err = _run(capsys, "sweep", study, "--quiet", "--plot", png)  # its own: replaced
    assert code == 0, err


def test_a_failed_report_leaves_no_folder(study, capsys, tmp_path, monkeypatch):
    from mechtol.cli import report

    def broken(result, out, *holds):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(report, "_write_report", broken)
    code, err = _run(capsys, "synthesize", study, "--quiet", "--report", tmp_path / "a" / "b")
    assert code == 1 and "No space left on device" in err
    assert _listing(tmp_path) == ["study.toml"]
