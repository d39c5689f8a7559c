"""The command line's signals and warnings: SIGTERM as an exception (clean-ups run), warnings
as one line without source paths."""

from __future__ import annotations

import signal
import warnings
from collections.abc import Iterator
from contextlib import contextmanager

from ..errors import one_line
from ..study.workers import handling

__all__ = ["Terminated", "one_line_warnings", "terminate_on_sigterm"]


class Terminated(BaseException):
    """SIGTERM arrived (raised in the main thread, like KeyboardInterrupt for Ctrl-C)."""


@contextmanager
def terminate_on_sigterm() -> Iterator[None]:
    """Turn SIGTERM into :class:`Terminated` in the main thread while the block runs, so that
    ``finally`` clauses (ending the workers) run; the previous handler comes back after."""
    with handling(signal.SIGTERM, _raise_terminated):
        yield


def _raise_terminated(signum, frame) -> None:
    raise Terminated()


@contextmanager
def one_line_warnings(write) -> Iterator[None]:
    """Print warnings as ``mechtol: warning: message`` (one line, no source path) through
    ``write(text)`` while the block runs."""

    def show(message, category, filename, lineno, file=None, line=None) -> None:
        write(f"mechtol: warning: {one_line(str(message))}")

    with warnings.catch_warnings():
        warnings.showwarning = show
        yield
