"""Forked helpers fork only from a single-threaded process: with another thread alive (a
test runner's IO thread, a progress bar) a lock it holds at the fork would stay held in the
child, so the work runs in-process instead — the same results, in order."""

import os
import threading

from mechtol.design.dimensioning import fork_is_safe, forked_map


def test_with_another_thread_alive_the_work_runs_here():
    stop = threading.Event()
    t = threading.Thread(target=stop.wait, daemon=True)
    t.start()
    try:
        assert not fork_is_safe()
        assert forked_map(lambda x: (x * x, os.getpid()), [1, 2, 3], 2) == [
            (1, os.getpid()), (4, os.getpid()), (9, os.getpid())]
    finally:
        stop.set()
        t.join()
