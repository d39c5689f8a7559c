"""Small input checks shared by the public functions (private)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InputError


def finite_vector(value: ArrayLike, name: str, length: int | None = None) -> NDArray[np.float64]:
    """Return ``value`` as a 1-D float array, or raise naming the bad entry."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be numeric, got {value!r}") from exc
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1:
        raise InputError(f"{name} must be a vector, got an array of shape {arr.shape}")
    if length is not None and arr.size != length:
        raise InputError(f"{name} must have {length} entries, got {arr.size}: {arr.tolist()}")
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        i = int(bad[0])
        raise InputError(f"{name}[{i}] is {float(arr[i])}; every entry must be finite")
    return arr


def finite_array(value: ArrayLike, name: str, ndim: int) -> NDArray[np.float64]:
    """Return ``value`` as a finite float array of ``ndim`` dimensions."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be numeric, got {value!r}") from exc
    if arr.ndim != ndim:
        raise InputError(f"{name} must have {ndim} dimensions, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        idx = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        raise InputError(f"{name}{list(idx)} is {float(arr[idx])}; every entry must be finite")
    return arr


def positive_scalar(value: float, name: str) -> float:
    """Return ``value`` as a float that is finite and strictly positive."""
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be a number, got {value!r}") from exc
    if not np.isfinite(v) or v <= 0.0:
        raise InputError(f"{name} must be finite and > 0, got {value!r}")
    return v
