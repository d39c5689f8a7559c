"""Signals, processes and one-line messages of the command line.

Local sweeps run on worker processes that ignore Ctrl-C (the main process decides): the first
Ctrl-C stops the sweep and keeps the finished designs, a second one exits at once, and
SIGTERM ends the workers with the main process (on Linux the workers also die with their
parent, whatever kills it).  Warnings are printed as one line, without source paths.
"""

from __future__ import annotations

import os
import signal
import sys
import time
import warnings
from collections import deque
from collections.abc import Iterable, Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from contextlib import contextmanager

from ..errors import one_line

__all__ = ["Terminated", "completed", "deferred_interrupt", "local_executor", "one_line",
           "one_line_warnings", "second_interrupt_exits", "stop_executor",
           "terminate_on_sigterm", "worker_count"]  # fmt: skip


class Terminated(BaseException):
    """SIGTERM arrived (raised in the main thread, like KeyboardInterrupt for Ctrl-C)."""


def worker_count(requested: int | None, tasks: int) -> int:
    """Worker processes for ``tasks`` designs: the request, capped at the work and the CPUs."""
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    n = (cpus or 1) if requested is None else requested
    return max(1, min(n, cpus or 1, tasks))


def _worker_init() -> None:
    """In each worker: Ctrl-C is the main process's business; die with the parent (Linux);
    no warnings (one per design would flood the terminal)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    warnings.simplefilter("ignore")  # a design's problem is its note, not a line per design
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass


def local_executor(workers: int) -> ProcessPoolExecutor:
    """A process pool whose workers ignore Ctrl-C and end with their parent."""
    return ProcessPoolExecutor(max_workers=workers, initializer=_worker_init)


def completed(futures: Iterable[Future]) -> Iterator[Future]:
    """The futures as they finish, as ``as_completed`` yields them, but sharing no lock with
    the executor's thread while waiting: a Ctrl-C between a lock's acquisition and its
    ``with`` block leaves it held (a CPython race), and as_completed's per-result locks then
    hung the executor's thread and the exit.  A callback notes each finished future (a deque
    append, atomic); the wait is a short sleep."""
    fs = list(futures)
    finished: deque[Future] = deque()
    with deferred_interrupt():
        for f in fs:
            f.add_done_callback(finished.append)
    for _ in fs:
        while not finished:
            time.sleep(0.005)
        yield finished.popleft()


@contextmanager
def deferred_interrupt() -> Iterator[None]:
    """Ctrl-C during the block is raised at its end, not inside it (submitting work and
    registering callbacks take locks the executor's thread needs: see :func:`completed`)."""
    if signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        yield  # ignored, or someone else's handler: theirs to run
        return
    got: list[int] = []
    with _handling(signal.SIGINT, lambda signum, frame: got.append(signum)):
        yield
    if got:
        raise KeyboardInterrupt


@contextmanager
def _handling(signum: int, handler) -> Iterator[None]:
    """``handler`` for ``signum`` while the block runs, the previous one after; outside the
    main thread (where Python takes no handler) signals are left alone."""
    try:
        old = signal.signal(signum, handler)
    except ValueError:
        yield
        return
    try:
        yield
    finally:
        signal.signal(signum, old)


def stop_executor(ex: Executor) -> None:
    """Stop at once: cancel what has not started and end the local workers still running
    (their designs are lost; the finished ones are kept by the caller)."""
    procs = list((getattr(ex, "_processes", None) or {}).values())
    for p in procs:
        try:
            p.terminate()
        except (OSError, AttributeError, ValueError):
            pass
    try:
        ex.shutdown(wait=False, cancel_futures=True)
    except TypeError:  # Dask's ClientExecutor has no cancel_futures
        ex.shutdown(wait=False)
    for p in procs:
        try:
            p.join(timeout=2)
            if p.is_alive():
                p.kill()
                p.join(timeout=1)
        except (OSError, AttributeError, ValueError, AssertionError):
            pass


@contextmanager
def terminate_on_sigterm() -> Iterator[None]:
    """Turn SIGTERM into :class:`Terminated` in the main thread while the block runs, so that
    ``finally`` clauses (ending the workers) run; the previous handler comes back after."""
    with _handling(signal.SIGTERM, _raise_terminated):
        yield


def _raise_terminated(signum, frame) -> None:
    raise Terminated()


@contextmanager
def second_interrupt_exits() -> Iterator[None]:
    """After a first Ctrl-C has been handled: a second one exits at once (code 130)."""
    with _handling(signal.SIGINT, _exit_now):
        yield


def _exit_now(signum, frame) -> None:
    sys.stderr.write("mechtol: interrupted again: exiting\n")
    sys.stderr.flush()
    os._exit(130)


@contextmanager
def one_line_warnings(write) -> Iterator[None]:
    """Print warnings as ``mechtol: warning: message`` (one line, no source path) through
    ``write(text)`` while the block runs."""

    def show(message, category, filename, lineno, file=None, line=None) -> None:
        write(f"mechtol: warning: {one_line(str(message))}")

    with warnings.catch_warnings():
        warnings.showwarning = show
        yield
