"""Command-line interface: a thin layer over the library.

``mechtol cases`` lists the case studies; ``mechtol reproduce`` runs them and
prints ``quantity | paper | mechtol | status`` tables (or JSON) and writes the
figures (:mod:`.reproduce`); ``mechtol analyze | synthesize | validate | sweep | certify
SPEC`` run a study file (:mod:`.run`).  Errors are reported in one line with a non-zero exit code:
1 bad input, 2 usage, 3 internal error, 4 a validated table has rejects.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from .. import __version__
from ..errors import MechtolError, UsageError, one_line
from .arguments import folder_arg
from .commands import add_commands

if TYPE_CHECKING:  # rich, numpy and the library load after the arguments are read
    from rich.console import Console

EXIT_OK, EXIT_ERROR, EXIT_USAGE, EXIT_INTERNAL = 0, 1, 2, 3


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


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code (0 ok, 1 bad input, 2 usage, 3 internal error,
    4 rejects found by ``validate`` (or a violation found by ``certify``), 5 ``certify``
    undecided within its budget, 130 interrupted, 143 terminated)."""
    try:
        return _main(argv)
    except KeyboardInterrupt:  # before the command's own handling (reading the options)
        sys.stderr.write("mechtol: interrupted\n")
        return 130


def _main(argv: Sequence[str] | None) -> int:
    try:
        args = _parser().parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    except UsageError as exc:  # a bad option value: one line, exit 2 (plain: no rich yet)
        sys.stderr.write(f"mechtol: error: {one_line(str(exc))}\n")
        return EXIT_USAGE
    from rich.text import Text

    from .._files import forget_inputs
    from .signals import Terminated, one_line_warnings, terminate_on_sigterm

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
    from .reproduce import cases_table, json_safe, reproduce

    if args.command == "cases":
        cases_table(console)
        return EXIT_OK
    if args.command in ("analyze", "synthesize", "validate", "sweep", "certify"):
        from ..study.workers import tune_malloc
        from .run import run as run_study  # numpy and the library load here

        # this process computes too (serially, or the certificate's own rounds): its large
        # temporaries from the heap, not mapped afresh each time (certify 10-15 % faster)
        tune_malloc()
        return run_study(args, console, err, json_safe)
    return reproduce(args, console)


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

