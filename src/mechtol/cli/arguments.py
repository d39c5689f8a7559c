"""Option values of the study commands, checked where argparse reads them (usage errors,
exit 2) and output paths checked before anything is computed."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["check_combinations", "check_outputs", "folder_arg", "nonnegative_int",
           "output_file_arg", "positive_float", "positive_int", "sample_count", "scheduler_arg"]

PLOT_FORMATS = (".png", ".pdf", ".svg")
TABLE_FORMATS = (".toml", ".csv")


def _whole(text: str, low: int, high: int | None = None) -> int:
    try:
        value = int(text)
    except ValueError:
        value = low - 1
    if value < low:
        raise argparse.ArgumentTypeError(f"expected a whole number ≥ {low}, got {text!r}")
    if high is not None and value > high:
        raise argparse.ArgumentTypeError(f"expected at most {high:,}, got {text!r}")
    return value


MAX_SAMPLES = 10_000_000  # Monte Carlo samples per pose (the full model runs ~1e6 a second)


def sample_count(text: str) -> int:
    """Monte Carlo samples: an integer in 1 … :data:`MAX_SAMPLES`."""
    return _whole(text, 1, MAX_SAMPLES)


def positive_int(text: str) -> int:
    """An integer ≥ 1 (``1000``, ``10_000``; not ``0``, ``-3`` or ``3e9``)."""
    return _whole(text, 1)


def nonnegative_int(text: str) -> int:
    """An integer ≥ 0 (a seed)."""
    return _whole(text, 0)


def positive_float(text: str) -> float:
    """A finite number > 0 (seconds: ``120``, ``0.5``)."""
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not 0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}")
    return value


def folder_arg(text: str) -> Path:
    """A folder name (not empty)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("expected a folder name, got an empty one")
    return Path(text)


def output_file_arg(text: str) -> Path:
    """A file name (not empty): an input's or an output's."""
    if not text.strip():
        raise argparse.ArgumentTypeError("expected a file name, got an empty one")
    return Path(text)


def scheduler_arg(text: str) -> str:
    """A Dask scheduler address (not empty: an empty one would silently run here)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("expected a scheduler address (tcp://host:port), got "
                                         "an empty one")  # fmt: skip
    return text


def check_outputs(args: argparse.Namespace) -> None:
    """Refuse outputs that cannot be written before the study is computed."""
    from ..errors import InputError
    from .safety import check_output_file, check_report_dir

    force = getattr(args, "force", False)
    inputs = (getattr(args, "spec", None), getattr(args, "tolerances", None))
    if getattr(args, "report", None) is not None:
        check_report_dir(args.report, force=force)
    if getattr(args, "plot", None) is not None:
        check_output_file(args.plot, "--plot", PLOT_FORMATS, force=force, inputs=inputs)
    if getattr(args, "output", None) is not None:
        check_output_file(args.output, "--output", TABLE_FORMATS, force=force, inputs=inputs)
    if getattr(args, "poses_out", None) is not None:
        check_output_file(args.poses_out, "--poses-out", (".csv",), force=force, inputs=inputs)
        if getattr(args, "output", None) is not None and (
                Path(args.output).absolute() == Path(args.poses_out).absolute()):
            raise InputError(f"--poses-out {args.poses_out} is also the --output file")
        report = getattr(args, "report", None)
        if report is not None and Path(report).absolute() in Path(args.poses_out).absolute(
                ).parents:  # fmt: skip
            raise InputError(f"--poses-out {args.poses_out} is inside the --report folder "
                             f"{report}: the report writes its own files there")  # fmt: skip


def check_combinations(args: argparse.Namespace) -> None:
    """Refuse options that would have no effect, or that exclude each other, by name (a usage
    error, exit 2, before anything is read)."""
    from ..errors import UsageError

    def given(name: str) -> bool:
        value = getattr(args, name, None)
        return value not in (None, False, 0)

    if getattr(args, "certify", False):
        if args.method not in (None, "exact"):
            raise UsageError(f"--certify synthesises with the exact method; --method "
                             f"{args.method} cannot be combined with it")  # fmt: skip
        for name in ("compare", "report"):
            if given(name):
                raise UsageError(f"--{name} cannot be combined with --certify (the certified "
                                 "table is judged by its certificate)")  # fmt: skip
    if args.command == "synthesize":
        if args.certify and args.no_certify:
            raise UsageError("--certify and --no-certify exclude each other")
        # the budget of a certification: --certify's, or the default one of a region study
        args.budget_given = [n for n in (*BUDGET_DEFAULTS, "scheduler")
                             if getattr(args, n, None) is not None]  # fmt: skip
        if args.no_certify and args.budget_given:
            name = args.budget_given[0].replace("_", "-")
            raise UsageError(f"--{name} applies to the certification, which --no-certify "
                             "skips")  # fmt: skip
    if given("scheduler") and given("workers"):
        raise UsageError("--workers and --scheduler exclude each other: local worker "
                         "processes, or the Dask cluster's")  # fmt: skip
    if args.command in ("synthesize", "certify"):
        for name, value in BUDGET_DEFAULTS.items():
            if getattr(args, name, None) is None:
                setattr(args, name, value)


BUDGET_DEFAULTS = {"time_budget": 120.0, "max_boxes": 200_000, "workers": 0}
