"""The issued tolerance table as a file: ``.toml`` (what ``mechtol validate --tolerances``
reads) or ``.csv`` (name, nominal, tolerance, unit, contribution) for a shop.

The values written are the issued texts (:class:`~mechtol.tolerancing.rounding.IssuedTable`):
the same characters that were read back and verified, so the file passes ``validate`` at its
written precision.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from ..errors import MechtolError
from ..units import format_percent

__all__ = ["table_csv", "table_toml", "write_table"]


def _key(name: str) -> str:
    """A TOML key: bare when it may be, else a quoted string."""
    bare = name.replace("_", "").replace("-", "").isalnum() and name.isascii()
    return name if bare else _string(name)


def _string(text: str) -> str:
    """A TOML basic string: JSON's escapes, and DEL (which TOML refuses raw) as ``\u007f``."""
    return json.dumps(text, ensure_ascii=False).replace("\x7f", "\\u007f")


class _Statistical:
    """A synthesis's statistical table as the writers read an issued one (the study asked for
    a reject-rate target: that table is the one to issue)."""

    def __init__(self, result) -> None:
        from .texts import rate_text

        stat = result.statistical
        self.study = result.study
        self.names, self.texts = result.study.variables, result.statistical_texts
        self.grades = (None,) * len(self.names)
        r = stat.table.rate
        self.passed = stat.table.target is None or r.worst_rate <= stat.table.target
        robots = "" if stat.robots is None else (
            f"; {stat.robots.text()} fail at one pose or more (95 %, linear model"
            + (f"; target {rate_text(stat.settings.reject_rate)} of robots)"
               if stat.settings.per == "robot" and stat.table.method == "target" else ")"))
        from .statistical import simulated_pose_text

        sim = simulated_pose_text(stat.robots, r)
        if sim and stat.table.target is not None:  # bounded errors: the simulated worst pose
            self.passed = stat.robots.pose_upper() <= stat.table.target
        self.header = (f"statistical tolerance table ({stat.table.method}, "
                       f"{r.distribution.describe()}); certified reject rate ≤ "
                       f"{rate_text(r.worst_rate)} at the worst pose ({r.worst_pose}), each "
                       f"pose alone{sim}{robots}")  # fmt: skip
        self.issued, self.box = self, _NoBox()


class _NoBox:
    method, influence = "statistical", None


def _view(result):
    return _Statistical(result) if getattr(result, "statistical", None) is not None else result


def table_toml(result, holds: str | None = None) -> str:
    """The ``[tolerances]`` table of a synthesis, one ``name = "value unit"`` per line (the
    statistical table when the study sets a reject-rate target)."""
    result = _view(result)
    st, t = result.study, result.issued
    what = getattr(t, "header", None) or (f"({result.box.method}); "
                                          f"{'verified: no rejects' if t.passed else 'REJECTS'}")
    if holds is not None:
        what = f"{what}; {holds}"
    lines = [f"# issued tolerance table of {_string(st.name)} {what}",
             "[tolerances]"]  # fmt: skip
    for name, text, grade in zip(st.variables, t.texts, t.grades):  # not a calibration's noise
        comment = f"  # {grade}" if grade else ""
        lines.append(f"{_key(name)} = {_string(text)}{comment}")
    return "\n".join(lines) + "\n"


def _rows(result) -> list[list[str]]:
    result = _view(result)
    st, t = result.study, result.issued
    contrib = getattr(t, "contributions", None)  # the issued table's (none for a statistical)
    contrib = np.full(len(t.names), np.nan) if contrib is None else contrib
    rows = []
    for i, (name, text) in enumerate(zip(st.variables, t.texts)):
        value, _, unit = text.partition(" ")
        share = "" if contrib[i] != contrib[i] else format_percent(contrib[i], 2)
        rows.append([name, f"{st.nominal_value(name):.10g}", st.nominal_unit(name), value, unit,
                     t.grades[i] or "", share])  # fmt: skip
    return rows


def table_csv(result) -> str:
    """CSV: name, nominal and its unit (as a drawing gives it: mm, deg), tolerance (±) and
    its unit (the report's: um, arcsec), ISO grade, contribution to the worst error (%)."""
    import io

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\r\n")  # RFC 4180: a CR or LF in a name is quoted
    w.writerow(["name", "nominal", "nominal unit", "tolerance", "unit", "grade",
                "contribution_percent"])  # fmt: skip
    w.writerows(_rows(result))
    return buf.getvalue()


def write_table(result, path: str | Path, *, force: bool = False, holds: str | None = None
                ) -> Path:  # fmt: skip
    """Write the issued table of a synthesis to ``path`` (``.toml`` or ``.csv``): anything
    with its ``study``, ``issued`` table and ``box``.  Never over an input of the run, through
    a link, or over a file mechtol did not write unless ``force``
    (:func:`mechtol._files.write_atomic`); ``holds`` says what the table holds when it is
    less than the study's task (a region's sampled postures only)."""
    from .._files import write_atomic

    p = Path(path)
    if not all(hasattr(result, a) for a in ("study", "issued", "box")):
        raise MechtolError("--output writes the table of synthesize")
    if p.suffix.lower() not in (".toml", ".csv"):
        raise MechtolError(f"--output {p}: give a .toml or .csv file name")
    text = table_toml(result, holds) if p.suffix.lower() == ".toml" else table_csv(result)
    return write_atomic(p, text, "--output", force=force)
