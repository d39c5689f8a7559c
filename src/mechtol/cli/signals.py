"""The command line's signals and warnings: SIGTERM as an exception (clean-ups run), warnings
as one line without source paths."""

from __future__ import annotations

import os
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
    _OWNER[0] = os.getpid()
    with handling(signal.SIGTERM, _raise_terminated):
        yield


_OWNER = [0]  # the process that turned SIGTERM into Terminated (its forks inherit the handler)


def _raise_terminated(signum, frame) -> None:
    if os.getpid() != _OWNER[0]:  # a forked worker: end as SIGTERM ends a process
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        os.kill(os.getpid(), signal.SIGTERM)
        return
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
