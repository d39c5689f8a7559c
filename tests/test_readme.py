"""The README's commands and example stay true."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def _bash_blocks():
    return re.findall(r"```bash\n(.*?)```", README, re.S)


def test_readme_has_exactly_two_setup_commands_and_ci_runs_the_test_one_verbatim():
    blocks = [b.strip() for b in _bash_blocks()]
    assert len(blocks) == 2
    run, test = blocks
    assert "mechtol reproduce" in run and "pytest" in test
    ci = (ROOT / ".ci" / "run").read_text().strip().splitlines()
    assert test in ci  # a line of its own, verbatim (a second pass with two BLAS threads follows)
    assert ci.index(test) > max(i for i, line in enumerate(ci) if line.startswith("rm -rf .venv"))


def test_readme_python_example_runs(capsys):
    code = re.findall(r"```python\n(.*?)```", README, re.S)[0]
    exec(compile(code, "README.md", "exec"), {})
    out = capsys.readouterr().out
    assert "optimal set" in out and "6.8739" in out
