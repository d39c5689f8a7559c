"""Worker processes and Ctrl-C while work runs on them (sweeps, certification sub-boxes).

Local workers ignore Ctrl-C (the main process decides: the first Ctrl-C stops a sweep and
keeps the finished designs) and end with their parent (on Linux whatever kills it); Ctrl-C
during the submission of work is raised at its end (:func:`deferred_interrupt`).  The command
line's own signals (SIGTERM, a second Ctrl-C) are :mod:`mechtol.cli.signals`.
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

__all__ = ["completed", "deferred_interrupt", "handling", "local_executor",
           "second_interrupt_exits", "stop_executor", "tune_malloc", "worker_count"]  # fmt: skip

_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # glibc's mallopt parameters


def tune_malloc() -> bool:
    """In a worker, glibc's allocator as a compute process wants it: large temporaries from
    the heap (mmap threshold 32 MiB, the most glibc allows), memory returned to the system
    beyond 1 GiB free.  Dask's nanny starts workers with ``MALLOC_TRIM_THRESHOLD_=65536``,
    which also fixes the mmap threshold at its 128 kB minimum: every sub-box batch's arrays
    are then mapped and unmapped, and certification ran 3× slower there (0.30 s a chunk of
    256 sub-boxes against 0.09 s).  Whether it applied (False off glibc)."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6")
        return bool(libc.mallopt(_M_MMAP_THRESHOLD, 32 << 20)
                    and libc.mallopt(_M_TRIM_THRESHOLD, 1 << 30))  # fmt: skip
    except (OSError, AttributeError):
        return False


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
    with handling(signal.SIGINT, lambda signum, frame: got.append(signum)):
        yield
    if got:
        raise KeyboardInterrupt


@contextmanager
def handling(signum: int, handler) -> Iterator[None]:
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
    # the executor's manager thread closes its wake-up pipe once it sees the workers gone;
    # wait for it, or the interpreter's exit hook can write to the pipe as it closes (a
    # CPython 3.11 race: "Exception ignored … Bad file descriptor" after "terminated")
    manager = getattr(ex, "_executor_manager_thread", None)
    if manager is not None and manager.is_alive():
        manager.join(timeout=5)


@contextmanager
def second_interrupt_exits() -> Iterator[None]:
    """After a first Ctrl-C has been handled: a second one exits at once (code 130)."""
    with handling(signal.SIGINT, _exit_now):
        yield


def _exit_now(signum, frame) -> None:
    sys.stderr.write("mechtol: interrupted again: exiting\n")
    sys.stderr.flush()
    os._exit(130)
