"""Options that would have no effect, or that exclude each other, are refused by name as a
usage error (issue 30, point 3): exit 2, one line, before the study is read."""

import pytest

from mechtol.cli import main


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["synthesize", "S", "--certify", "--method", "caro"], "--method caro cannot"),
        (["synthesize", "S", "--certify", "--compare"], "--compare cannot be combined"),
        (["synthesize", "S", "--certify", "--report", "r"], "--report cannot be combined"),
        (["synthesize", "S", "--no-certify", "--time-budget", "5"],
         "--time-budget applies to the certification, which --no-certify skips"),
        (["synthesize", "S", "--no-certify", "--workers", "2"], "--workers applies to the c"),
        (["synthesize", "S", "--certify", "--no-certify"], "exclude each other"),
        (["certify", "S", "--tolerances", "t.toml", "--workers", "2", "--scheduler", "tcp://x"],
         "--workers and --scheduler exclude each other"),
        (["sweep", "S", "--workers", "2", "--scheduler", "tcp://x"], "exclude each other"),
    ],
)
def test_combinations_without_effect_are_usage_errors(argv, says, capsys, tmp_path):
    argv = [str(tmp_path / "missing.toml") if a == "S" else a for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and says in err, err
