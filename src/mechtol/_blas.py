"""One BLAS thread around the local optimisers (private).

SLSQP's LAPACK calls round differently with two BLAS threads than with one, and its path (a
sequence of dependent steps) turns that last-bit difference into a different end point: a
result must not depend on ``OPENBLAS_NUM_THREADS``.  The problems it solves are small, so one
thread costs nothing.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager

_LOCK = threading.Lock()
_STATE: dict[str, object] = {"depth": 0, "limit": None, "controller": None}


def _controller():
    if _STATE["controller"] is None:
        # found once, after scipy's and numpy's BLAS are loaded (the optimisers import them)
        import scipy.optimize  # noqa: F401
        from threadpoolctl import ThreadpoolController

        _STATE["controller"] = ThreadpoolController()
    return _STATE["controller"]


@contextmanager
def one_blas_thread() -> Iterator[None]:
    """Every loaded BLAS on one thread inside the block, restored when the last block using it
    (in any thread: the limit is process-wide, so it is counted) ends."""
    with _LOCK:
        if _STATE["depth"] == 0:
            _STATE["limit"] = _controller().limit(limits=1, user_api="blas")
        _STATE["depth"] += 1
    try:
        yield
    finally:
        with _LOCK:
            _STATE["depth"] -= 1
            if _STATE["depth"] == 0:
                _STATE["limit"].restore_original_limits()
                _STATE["limit"] = None
