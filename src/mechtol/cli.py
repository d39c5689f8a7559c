"""Command-line interface: a thin layer over the library.

``mechtol cases`` lists the case studies; ``mechtol reproduce`` runs them and
prints ``quantity | paper | mechtol | status`` tables (or JSON) and writes the
figures; ``mechtol analyze | synthesize | validate SPEC`` run a study file
(``cli_study``).  Errors are reported in one line with a non-zero exit code:
1 bad input, 2 usage, 3 internal error, 4 a validated table has rejects.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from . import __version__
from .errors import MechtolError, UsageError, one_line
from .study.commands import add_commands
from .study.options import folder_arg

if TYPE_CHECKING:  # rich, numpy and the library load after the arguments are read
    from rich.console import Console
    from rich.table import Table

EXIT_OK, EXIT_ERROR, EXIT_USAGE, EXIT_INTERNAL = 0, 1, 2, 3
_STYLE = {"match": "green", "explained": "blue", "differs": "yellow", "info": "cyan"}


class _Parser(argparse.ArgumentParser):
    """argparse with its errors as one line (``UsageError``, exit 2) instead of the usage."""

    def error(self, message: str):
        raise UsageError(f"{self.prog}: {message} (see --help)")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="mechtol",
        description="Robust design and tolerance synthesis of mechanisms and robot manipulators.",
    )
    p.add_argument("--version", action="version", version=f"mechtol {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser("cases", help="list the built-in case studies")
    rep = sub.add_parser("reproduce", help="reproduce the published case studies")
    rep.add_argument("case", nargs="*", help="case names (default: all); see 'mechtol cases'")
    rep.add_argument(
        "--out",
        type=folder_arg,
        default=Path("mechtol-output"),
        help="folder for the figures (default: %(default)s)",
    )
    rep.add_argument("--json", action="store_true", help="print the rows as JSON")
    rep.add_argument("--no-figures", action="store_true", help="do not write figures")
    add_commands(sub)
    return p


def _cases_table(console: Console) -> None:
    from rich.table import Table

    from .cases.catalog import CATALOG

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


def _reproduce(args: argparse.Namespace, console: Console) -> int:
    # the cases run in forked processes, one per core: one BLAS thread each (set before numpy
    # loads; OpenBLAS's waiting threads spin, and two processes' threads slowed both 10x)
    if "numpy" not in sys.modules:
        for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ.setdefault(var, "1")
    from .cases import CASES, get_case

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
        doc = _json_safe({"mechtol": __version__, "cases": out})
        print(json.dumps(doc, indent=2, ensure_ascii=False, allow_nan=False))
    return EXIT_OK


def _case_runs(names: list[str], args: argparse.Namespace, style: tuple) -> tuple[list, object]:
    """One callable per case giving its printed text and JSON document, in order, and a
    ``stop()`` that abandons the rest.  Several cases run at once in forked processes, the
    longest first (the cases are independent and each prints only when its turn comes); one
    case, or no fork, runs here."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    from .cases.catalog import CATALOG

    workers = min(len(names), os.cpu_count() or 1, 2)
    if workers < 2 or "fork" not in mp.get_all_start_methods():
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

    from .cases import CASES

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


def _json_safe(obj):
    """NaN and infinities (a failed method, an infinite axis) become null: valid JSON."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    return obj


def _check_out_dir(out: Path) -> None:
    """Fail before computing anything if the figures cannot be written."""
    if out.is_symlink():
        raise MechtolError(f"--out {out}: is a symbolic link; mechtol does not follow it")
    if out.exists() and not out.is_dir():
        raise MechtolError(f"--out {out} exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".mechtol-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise MechtolError(f"cannot write figures to --out {out}: {exc.strerror or exc}") from None


class _null:
    def __enter__(self) -> None:
        return None

    def __exit__(self, *exc: object) -> None:
        return None


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code (0 ok, 1 bad input, 2 usage, 3 internal error,
    4 rejects found by ``validate`` (or a violation found by ``certify``), 5 ``certify``
    undecided within its budget)."""
    try:
        args = _parser().parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    except UsageError as exc:  # a bad option value: one line, exit 2 (plain: no rich yet)
        sys.stderr.write(f"mechtol: error: {one_line(str(exc))}\n")
        return EXIT_USAGE
    from rich.text import Text

    from ._files import forget_inputs
    from .study.signals import Terminated, one_line_warnings, terminate_on_sigterm

    console, err = _consoles()
    forget_inputs()  # this run's inputs are the files it reads

    # warnings are held until the command succeeds: an error is one line on stderr (the
    # warnings that led to it are its consequences, and the error says what to change)
    held: list[str] = []
    try:
        # SIGTERM as an exception: the clean-ups run (a file being written is removed)
        with one_line_warnings(held.append), terminate_on_sigterm():
            code = _command(args, console, err)
        for text in dict.fromkeys(held):
            err.print(Text(text), soft_wrap=True)
        return code
    except MechtolError as exc:
        _error(err, "error", str(exc))
        usage = isinstance(exc, UsageError) or "unknown case" in str(exc)
        return EXIT_USAGE if usage else EXIT_ERROR
    except OSError as exc:  # e.g. the disk filled up while writing a figure
        _error(err, "error", str(exc))
        return EXIT_ERROR
    except KeyboardInterrupt:
        _error(err, "interrupted", "")
        return 130
    except Terminated:
        _error(err, "terminated", "")
        return 143
    except RecursionError:  # deeply nested input (TOML, XML) that the parsers recurse into
        _error(err, "error", "the input is nested too deeply to read")
        return EXIT_ERROR
    except Exception as exc:  # a bug: one line, not a traceback; MECHTOL_DEBUG=1 re-raises
        if os.environ.get("MECHTOL_DEBUG"):
            raise
        _error(err, "internal error", f"{type(exc).__name__}: {exc} "
               "(please report it; MECHTOL_DEBUG=1 shows the traceback)")  # fmt: skip
        return EXIT_INTERNAL


def _command(args: argparse.Namespace, console: Console, err: Console) -> int:
    if args.command == "cases":
        _cases_table(console)
        return EXIT_OK
    if args.command in ("analyze", "synthesize", "validate", "sweep", "certify"):
        from .study.cli import run as run_study  # numpy and the library load here

        return run_study(args, console, err, _json_safe)
    return _reproduce(args, console)


def _consoles() -> tuple[Console, Console]:
    """stdout and stderr: wide tables when piped to a file or CI log, the terminal's width
    otherwise."""
    from rich.console import Console

    return (Console(width=None if sys.stdout.isatty() else 180),
            Console(stderr=True, width=None if sys.stderr.isatty() else 180))  # fmt: skip


def _error(err: Console, kind: str, message: str) -> None:
    """One line on stderr: the message printed literally (no markup, no wrapping)."""
    from rich.text import Text

    text = Text(f"mechtol: {kind}" + (":" if message else ""), style="red")
    if message:
        text.append(" " + one_line(message))
    err.print(text, soft_wrap=True, highlight=False)


if __name__ == "__main__":
    sys.exit(main())
