#!/usr/bin/env python3
"""Write the reproduction tables of docs/reproduction.md and docs/par2.md from
``mechtol reproduce --json``, and check the prose around them.

Each case's table sits between ``<!-- rows: CASE -->`` and ``<!-- /rows: CASE -->``: every
row of the JSON, in its order, with its columns as printed.  The prose around the tables is
written by hand; ``--check`` also lists each number in it that no row of the JSON gives (to
the digits the prose shows), so that no number in the docs differs from the reproduction.

    python scripts/docs_tables.py                  # reproduce, then rewrite the docs' tables
    python scripts/docs_tables.py --json rep.json  # from a saved `mechtol reproduce --json`
    python scripts/docs_tables.py --check          # exit 1, with a diff, when the docs differ

tests/test_docs_tables.py runs the check on every test run.
"""

from __future__ import annotations

import argparse
import difflib
import json
import re
import subprocess
import sys
from decimal import Decimal
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ("docs/reproduction.md", "docs/par2.md")
COLUMNS = ("quantity", "paper", "mechtol", "unit", "status", "note", "source")
BLOCK = re.compile(r"(<!-- rows: (\S+) -->\n)(.*?)(<!-- /rows: \2 -->)", re.S)
# a number as prose writes it: 143,651 or 0.5607 or 2.78e-9 (no sign: − and - are dashes too)
NUMBER = re.compile(r"(?<![\w.])\d{1,3}(?:,\d{3})+(?![\d])|(?<![\w.])\d+(?:\.\d+)?(?:e[-−]?\d+)?")
# numbers that name a place in a paper or a document (eqs 4-5, sec. 2.3, Table 2, P9), not a value
REFERENCE = re.compile(
    r"(?:eqs?\.?|secs?\.?|[Tt]ables?|[Ff]igs?\.?|[Cc]orrections?|P|PUMA|doi:\S*|Des\.)"
    r"\s*(?:\d+(?:\.\d+)?\s*(?:[–,-]|and|or|to)\s*)*$"
)


def table(rows: list[dict]) -> str:
    """The markdown table of one case's rows, every column as the JSON has it."""

    def cell(text: object) -> str:
        return str(text).replace("|", "\\|").replace("\n", " ") or " "

    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join(cell(r[c]) for c in COLUMNS) + " |" for r in rows if "status" in r]
    return "\n".join(lines) + "\n"


def render(text: str, cases: dict[str, list[dict]]) -> str:
    """``text`` with each generated block rewritten from ``cases`` (name -> rows)."""

    def block(m: re.Match) -> str:
        name = m.group(2)
        if name not in cases:
            raise SystemExit(f"docs: a table of case {name!r}, which the reproduction lacks")
        return m.group(1) + table(cases[name]) + m.group(4)

    return BLOCK.sub(block, text)


def prose(text: str) -> str:
    """``text`` without its generated tables."""
    return BLOCK.sub("", text)


def _values(cases: dict[str, list[dict]]) -> list[Decimal]:
    out = []
    for rows in cases.values():
        for r in rows:
            texts = " ".join(str(r.get(c, "")) for c in (*COLUMNS, "title", "reference"))
            out += [_number(m.group()) for m in NUMBER.finditer(texts)]
            if isinstance(r.get("value"), (int, float)):
                out.append(Decimal(repr(float(r["value"]))))
    return out


def _number(token: str) -> Decimal:
    return Decimal(token.replace(",", "").replace("−", "-"))


def stray_numbers(text: str, cases: dict[str, list[dict]]) -> list[str]:
    """Numbers of the prose of ``text`` that no row gives to the digits the prose shows.

    A number matches when some number of the rows rounds to it (0.212 is 0.2120707 shown to
    three decimals).  Integers up to 20 and numbers that name a section, an equation, a
    table, a figure, a pose or a year are not values and are skipped.
    """
    values = _values(cases)
    out = []
    body = prose(text)
    for m in NUMBER.finditer(body):
        token = m.group()
        if REFERENCE.search(body[max(0, m.start() - 24) : m.start()]):
            continue
        if re.fullmatch(r"1e[-−]\d+", token):  # a stated tolerance ("to 1e-12"), not a value
            continue
        p = _number(token)
        if "." not in token and "e" not in token and (p <= 20 or 1900 <= p <= 2100):
            continue
        exp = p.as_tuple().exponent
        q = Decimal(1).scaleb(exp) if isinstance(exp, int) else Decimal(1)
        if not any(abs(v) .quantize(q) == p for v in values if abs(v) < 10**30):
            line = body.count("\n", 0, m.start()) + 1
            out.append(f"{token} (prose line {line})")
    return out


def reproduce_json() -> dict:
    """Run ``mechtol reproduce --json --no-figures`` with this interpreter."""
    run = "import sys; from mechtol.cli import main; sys.exit(main(sys.argv[1:]))"
    cmd = [sys.executable, "-c", run, "reproduce", "--json", "--no-figures"]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise SystemExit(f"mechtol reproduce failed:\n{done.stderr}")
    return json.loads(done.stdout)


def cases_of(doc: dict) -> dict[str, list[dict]]:
    """Case name -> rows of a ``mechtol reproduce --json`` document (the case's title and
    reference ride along as a row without columns, for the prose's numbers)."""
    return {
        c["name"]: [*c["rows"], {"title": c["title"], "reference": c["reference"]}]
        for c in doc["cases"]
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, help="a saved `mechtol reproduce --json` output")
    ap.add_argument("--check", action="store_true", help="change nothing; exit 1 on a diff")
    args = ap.parse_args(argv)
    doc = json.loads(args.json.read_text("utf-8")) if args.json else reproduce_json()
    cases = cases_of(doc)
    status = 0
    for rel in DOCS:
        path = ROOT / rel
        old = path.read_text("utf-8")
        new = render(old, cases)
        stray = stray_numbers(new, cases)
        if stray:
            print(f"{rel}: numbers no row gives: {', '.join(stray)}")
            status = 1
        if new == old:
            continue
        if args.check:
            sys.stdout.writelines(difflib.unified_diff(
                old.splitlines(True), new.splitlines(True), rel, f"{rel} (from the JSON)"
            ))  # fmt: skip
            status = 1
        else:
            path.write_text(new, "utf-8")
            print(f"wrote {rel}")
    return status


if __name__ == "__main__":
    sys.exit(main())
