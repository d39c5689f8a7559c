"""docs/reproduction.md and docs/par2.md are written from `mechtol reproduce --json`.

scripts/docs_tables.py writes every case's table between its markers; these tests fail when the
committed docs differ from what it writes, when a row of the JSON is missing from them, or when
a number of the hand-written prose is one that no row gives.
"""

import importlib.util
import json
import re
from pathlib import Path

import pytest

from mechtol.cases import CASES
from mechtol.cli import main
from mechtol.cli.reproduce import json_safe

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("docs_tables", ROOT / "scripts" / "docs_tables.py")
docs_tables = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(docs_tables)


@pytest.fixture(scope="module")
def cases(reports):
    doc = json_safe({"cases": [reports(name).to_dict() for name in CASES]})
    return docs_tables.cases_of(json.loads(json.dumps(doc, ensure_ascii=False)))


@pytest.mark.parametrize("rel", docs_tables.DOCS)
def test_the_committed_docs_are_what_the_script_writes(cases, rel):
    text = (ROOT / rel).read_text("utf-8")
    assert docs_tables.render(text, cases) == text, f"run: python scripts/docs_tables.py ({rel})"


@pytest.mark.parametrize("rel", docs_tables.DOCS)
def test_no_number_of_the_prose_differs_from_the_json(cases, rel):
    text = (ROOT / rel).read_text("utf-8")
    assert docs_tables.stray_numbers(text, cases) == []


def test_every_row_of_the_json_is_in_a_docs_table(cases):
    text = "".join((ROOT / rel).read_text("utf-8") for rel in docs_tables.DOCS)
    blocks = {m.group(2): m.group(3) for m in docs_tables.BLOCK.finditer(text)}
    assert set(blocks) == set(CASES)
    for name, rows in cases.items():
        lines = blocks[name].splitlines()[2:]  # below the header and the rule
        assert len(lines) == sum("status" in r for r in rows), name
        for r, line in zip((r for r in rows if "status" in r), lines):
            cells = re.split(r"(?<!\\) \| ", line.strip("| "))
            assert cells[0].replace("\\|", "|") == r["quantity"]
            assert cells[4] == r["status"]


def test_the_check_catches_a_changed_cell_and_a_changed_number(cases):
    text = (ROOT / "docs/par2.md").read_text("utf-8")
    assert "| 0.2120707 |" in text
    tampered = text.replace("| 0.2120707 |", "| 0.2120708 |")
    assert docs_tables.render(tampered, cases) == text  # the table is rewritten from the JSON
    # prose: 6.31 is max κ_J over the workspace (a row), 6.32 and 6.4 are not
    prose = "κ_J reaches 6.31 there; eq. 9 and Table 2 are places. "
    assert docs_tables.stray_numbers(prose, cases) == []
    stray = docs_tables.stray_numbers(prose + "Not 6.32, nor 6.4.", cases)
    assert [s.split()[0] for s in stray] == ["6.32", "6.4"]


def test_the_cli_json_gives_the_rows_the_docs_are_written_from(cases, capsys):
    assert main(["reproduce", "damper", "--json", "--no-figures"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert docs_tables.cases_of(doc)["damper"] == cases["damper"]
