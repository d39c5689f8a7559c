"""The study commands' arguments (``analyze``, ``synthesize``, ``validate``, ``sweep``,
``certify``): argparse only, so that ``mechtol --help`` and a usage error start without
numpy or rich."""

from __future__ import annotations

from pathlib import Path
from typing import get_args

from ..tolerancing.options import Method
from .arguments import (
    folder_arg,
    nonnegative_int,
    output_file_arg,
    positive_float,
    positive_int,
    sample_count,
    scheduler_arg,
)

__all__ = ["add_certify", "add_commands"]


def add_commands(sub) -> None:
    """Register the study commands on the CLI's subparsers."""
    a = sub.add_parser("analyze", help="sensitivity, RI1/RI2 and important parameters of a study")
    s = sub.add_parser("synthesize", help="synthesise the tolerance table of a study")
    v = sub.add_parser("validate", help="validate a given tolerance table for a study")
    w = sub.add_parser("sweep", help="RI2 and tolerance volume over the designs of [sweep]")
    for p in (a, s, v, w):
        p.add_argument("spec", type=output_file_arg, help="study file (TOML; see docs/spec.md)")
        p.add_argument("--json", action="store_true", help="print one JSON document")
        p.add_argument("--quiet", action="store_true", help="no progress output")
        _verbose(p)
    for p in (a, s):
        _poses_out(p)
    a.add_argument("--force", action="store_true",
                   help="replace a --poses-out file that mechtol did not write")
    s.add_argument(
        "--method",
        choices=get_args(Method),  # the registry's names (a test checks), without numpy
        help="override the study's method",
    )
    s.add_argument("--compare", action="store_true", help="also run and compare other methods")
    s.add_argument("--report", type=folder_arg, help="write an HTML and Markdown report here")
    s.add_argument("--output", type=Path,
                   help="write the issued table: .toml (read by validate --tolerances) or .csv")
    s.add_argument("--certify", action="store_true",
                   help="synthesise until the table is certified over the study's [poses] region "
                   "(the default for a study with a region, or sample ranges)")  # fmt: skip
    s.add_argument("--no-certify", action="store_true",
                   help="verify at the study's poses only, not over its region")
    _budget(s)
    add_certify(sub)
    v.add_argument("--tolerances", type=output_file_arg, required=True,
                   help="tolerance table (TOML, or the CSV of synthesize --output)")
    v.add_argument("--samples", type=sample_count, default=10_000,
                   help="Monte Carlo samples (at most 10,000,000)")
    v.add_argument("--seed", type=nonnegative_int, default=0, help="Monte Carlo seed")
    v.add_argument("--report", type=folder_arg, help="write an HTML and Markdown report here")
    for p in (s, v, w):
        p.add_argument("--force", action="store_true",
                       help="replace a file, or fill a non-empty folder, that mechtol did not "
                       "write (never an input of the run)")  # fmt: skip
    w.add_argument("--scheduler", type=scheduler_arg,
                   help="Dask scheduler address (tcp://…; needs mechtol[dask])")
    w.add_argument("--workers", type=positive_int,
                   help="local worker processes (default and cap: the CPUs)")  # fmt: skip
    w.add_argument("--plot", type=output_file_arg, help="write the sweep figure (PNG) here")


def add_certify(sub) -> None:
    """Register ``certify`` on the CLI's subparsers, and ``--certify`` on ``synthesize``."""
    c = sub.add_parser("certify", help="certify a tolerance table over the study's region")
    c.add_argument("spec", type=output_file_arg, help="study file (TOML) with a [poses] region")
    c.add_argument("--tolerances", type=output_file_arg, required=True,
                   help="tolerance table (TOML, or the CSV of synthesize --output)")
    _budget(c)
    c.add_argument("--rtol", type=positive_float,
                   help="also refine until the bound is within this share of the worst error "
                        "found (0.02: 2 %%): a tight worst case, not only a bound below C")
    c.add_argument("--json", action="store_true", help="print one JSON document")
    c.add_argument("--quiet", action="store_true", help="no progress output")
    c.add_argument("--force", action="store_true",
                   help="replace a --poses-out file that mechtol did not write")
    _verbose(c)
    _poses_out(c)


def _verbose(p) -> None:
    p.add_argument("--verbose", action="store_true",
                   help="say what reading the study ignored (a URDF's transmissions, branches)")


def _poses_out(p) -> None:
    p.add_argument("--poses-out", type=Path,
                   help="write the joint values used (CSV, in the study's angle unit)")


def _budget(p) -> None:
    # no argparse defaults: an option given without --certify is refused by name, and the
    # defaults (BUDGET_DEFAULTS) are filled in by check_combinations
    p.add_argument("--time-budget", type=positive_float,
                   help="seconds of branch and bound at most (default 120)")
    p.add_argument("--max-boxes", type=positive_int,
                   help="sub-boxes of the region at most (default 200000)")
    p.add_argument("--scheduler", type=scheduler_arg,
                   help="Dask scheduler address (tcp://…; needs mechtol[dask])")
    p.add_argument("--workers", type=nonnegative_int,
                   help="local worker processes for the sub-boxes (default 0: here)")
