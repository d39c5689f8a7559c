"""``mechtol cases`` and ``mechtol reproduce``: the case studies' tables (or JSON) and figures."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from .. import __version__
from ..errors import MechtolError, UsageError

if TYPE_CHECKING:  # rich, numpy and the library load after the arguments are read
    from rich.console import Console
    from rich.table import Table

__all__ = ["cases_table", "json_safe", "reproduce"]

EXIT_OK = 0
_STYLE = {"match": "green", "explained": "blue", "differs": "yellow", "info": "cyan"}


def cases_table(console: Console) -> None:
    from rich.table import Table

    from ..cases.catalog import CATALOG

    table = Table(title="mechtol case studies")
    table.add_column("name")
    table.add_column("study")
    table.add_column("reference")
    for c in CATALOG:
        table.add_row(c.name, c.title, c.reference)
    console.print(table)


def _report_table(report) -> Table:
    from rich.table import Table

    table = Table(title=report.title, show_lines=False)
    for col in ("quantity", "paper", "mechtol", "unit", "status", "note / reason"):
        table.add_column(col, overflow="fold")
    for r in report.rows:
        table.add_row(
            r.quantity, r.paper, r.mechtol, r.unit, f"[{_STYLE[r.status]}]{r.status}[/]", r.note
        )
    return table


def _comparison_table(report, rows) -> Table:
    """Every method's box on the case, validated the same way (tolerances in µm)."""
    from rich.table import Table

    names = next((r.box.names for r in rows if r.box is not None), ())
    table = Table(title=f"{report.name}: tolerance synthesis methods compared (C = 10 µm)")
    for col in (
        "method",
        *(f"Δ{n} (µm)" for n in names),
        "volume (µm^l)",
        "worst lin./C",
        "worst non-lin./C",
        "worst pose, corner",
        "rejects",
        "time (s)",
        "note",
    ):
        table.add_column(col, overflow="fold")
    for r in rows:
        if r.box is None:
            table.add_row(
                r.method, *("—" for _ in names), "—", "—", "—", "—", "—", f"{r.time:.3f}", r.note
            )
            continue
        table.add_row(
            r.method,
            *(f"{v * 1e6:.4f}" for v in r.tolerances),
            f"{r.volume * 1e6 ** len(names):.4g}",
            f"{r.worst_linear:.6f}",
            f"{r.worst_nonlinear:.6f}",
            f"{r.box.worst_pose} {r.box.worst_corner.tolist()}",
            "[red]yes[/]" if r.rejects else "[green]no[/]",
            f"{r.time:.3f}",
            r.note,
        )
    return table


def reproduce(args: argparse.Namespace, console: Console) -> int:
    # the cases run in forked processes, one per core: one BLAS thread each (set before numpy
    # loads; OpenBLAS's waiting threads spin, and two processes' threads slowed both 10x)
    if "numpy" not in sys.modules:
        for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ.setdefault(var, "1")
    from ..cases import CASES, get_case

    names = list(dict.fromkeys(n.lower() for n in args.case)) or list(CASES)  # no repeats
    try:
        modules = [get_case(n) for n in names]
    except KeyError as err:
        raise MechtolError(err.args[0]) from None
    if not args.no_figures:
        _check_out_dir(args.out)
    style = (console.width, console.color_system, console.is_terminal)
    out: list[dict] = []
    runs, stop = _case_runs([m.NAME for m in modules], args, style)
    try:
        for mod, done in zip(modules, runs):
            with console.status(f"reproducing {mod.NAME} …") if not args.json else _null():
                text, doc = done()
            if args.json:
                out.append(doc)
            else:
                sys.stdout.write(text)
                sys.stdout.flush()
    except BaseException:  # an error, a closed pipe or Ctrl-C: the other cases are not awaited
        stop()
        raise
    if args.json:
        doc = json_safe({"mechtol": __version__, "cases": out})
        print(json.dumps(doc, indent=2, ensure_ascii=False, allow_nan=False))
    return EXIT_OK


def _case_runs(names: list[str], args: argparse.Namespace, style: tuple) -> tuple[list, object]:
    """One callable per case giving its printed text and JSON document, in order, and a
    ``stop()`` that abandons the rest.  Several cases run at once in forked processes, the
    longest first (the cases are independent and each prints only when its turn comes); one
    case, or no fork, runs here."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    from ..cases.catalog import CATALOG
    from ..design.dimensioning import fork_is_safe

    workers = min(len(names), os.cpu_count() or 1, 2)
    if workers < 2 or not fork_is_safe():
        return [lambda n=n: _case_output(n, args, style) for n in names], lambda: None
    # its workers are not daemons, so a case can still fork its own (forked_map)
    pool = ProcessPoolExecutor(workers, mp_context=mp.get_context("fork"))
    cost = {c.name: c.cost for c in CATALOG}
    order = sorted(names, key=lambda n: -cost.get(n, 0.0))
    futures = {n: pool.submit(_case_in_worker, n, args, style) for n in order}

    def stop() -> None:
        pool.shutdown(wait=False, cancel_futures=True)
        for proc in list((getattr(pool, "_processes", None) or {}).values()):
            proc.terminate()

    def result(n: str, last: bool):
        text, doc, error = futures[n].result()
        if last:
            pool.shutdown(wait=True)
        if error is not None:  # re-raised here as what the serial run raises: one line, exit 1/2
            kind, message = error
            raise (UsageError if kind == "usage" else MechtolError)(message)
        return text, doc

    return [lambda n=n, i=i: result(n, i == len(names) - 1) for i, n in enumerate(names)], stop


def _case_in_worker(name: str, args: argparse.Namespace, style: tuple):
    """:func:`_case_output` in a worker: a library error travels back as its kind and message
    (some of its classes take several arguments and cannot be unpickled)."""
    try:
        return (*_case_output(name, args, style), None)
    except MechtolError as exc:
        return "", {}, ("usage" if isinstance(exc, UsageError) else "error", str(exc))


def _case_output(name: str, args: argparse.Namespace, style: tuple) -> tuple[str, dict]:
    """Reproduce one case (figures included): its tables as text, and its JSON document."""
    import io

    from rich.console import Console

    from ..cases import CASES

    mod = CASES[name]
    report = mod.reproduce()
    figs = [] if args.no_figures else [str(p) for p in mod.figures(report, args.out)]
    comparison = report.data.get("comparison", ())
    if args.json:
        doc = {**report.to_dict(), "figures": figs,
               "comparison": [m.to_dict() for m in comparison]}  # fmt: skip
        return "", doc
    width, colors, terminal = style
    buf = io.StringIO()
    console = Console(file=buf, width=width, color_system=colors, force_terminal=terminal)
    console.print(_report_table(report))
    if comparison:
        console.print(_comparison_table(report, comparison))
    c = report.counts
    console.print(
        f"{c['match']} match, {c['explained']} explained, "
        f"{c['differs']} differ (reason given), "
        f"{c['info']} info" + (f"; figures: {', '.join(figs)}" if figs else "")
    )
    return buf.getvalue(), {}


def json_safe(obj):
    """NaN and infinities (a failed method, an infinite axis) become null: valid JSON."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    return obj


def _check_out_dir(out: Path) -> None:
    """Fail before computing anything if the figures cannot be written: a link, a file, a
    folder that cannot be made or written, or one holding a figure mechtol did not write (it
    would be replaced)."""
    from .._files import FIGURES, written_by_mechtol

    if out.is_symlink():
        raise MechtolError(f"--out {out}: is a symbolic link; mechtol does not follow it")
    if out.exists() and not out.is_dir():
        raise MechtolError(f"--out {out} exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise MechtolError(f"cannot write figures to --out {out}: {exc.strerror or exc}") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise MechtolError(f"cannot write figures to --out {out}: the folder is not writable")
    foreign = sorted(p.name for p in out.iterdir() if p.suffix.lower() in FIGURES
                     and (p.is_symlink() or not p.is_file() or not written_by_mechtol(p)))
    if foreign:
        raise MechtolError(f"--out {out}: holds {foreign[0]}, a figure mechtol did not write "
                           "(or a link); choose another folder")  # fmt: skip


class _null:
    def __enter__(self) -> None:
        return None

    def __exit__(self, *exc: object) -> None:
        return None
