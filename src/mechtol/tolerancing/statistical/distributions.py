"""The distribution of each manufacturing error: normal, uniform or truncated normal."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from ...errors import InputError

__all__ = ["DISTRIBUTIONS", "ErrorDistribution"]

Kind = Literal["normal", "uniform", "truncnormal"]
DISTRIBUTIONS: tuple[str, ...] = ("normal", "uniform", "truncnormal")

# uniform(-Δ, Δ) precedes N(0, (π/8) Δ²) in the convex order (docs/statistical.md): the
# smallest Gaussian variance that dominates its stop-loss transform at 0, E|U|/2 = Δ/4
UNIFORM_PROXY = math.pi / 8


@dataclass(frozen=True)
class ErrorDistribution:
    """How each error ``δx_j`` is distributed in its tolerance ``±Δ_j`` (independent errors).

    Parameters
    ----------
    kind : {"normal", "uniform", "truncnormal"}
        ``normal``: N(0, σ²) with ``Δ = k σ``; ``uniform`` on ``[-Δ, Δ]``; ``truncnormal``:
        N(0, σ²) with ``Δ = k σ``, truncated at ``±Δ`` (a sorted process).
    k : float, sequence of float or mapping of str to float
        ``Δ / σ`` of the normal and truncated normal kinds (3: Cp = 1), one value for all
        variables, one per variable (in order), or by variable name (the others 3).  Not used
        by ``uniform``.

    Examples
    --------
    >>> d = ErrorDistribution("normal", k=3)
    >>> d.sigma([3e-6, 6e-6]).tolist()
    [1e-06, 2e-06]
    >>> round(float(ErrorDistribution("uniform").variance([3e-6])[0] / 3e-12), 12)  # Δ²/3
    1.0
    """

    kind: Kind = "normal"
    k: float | tuple[float, ...] | Mapping[str, float] = 3.0

    def __post_init__(self) -> None:
        if self.kind not in DISTRIBUTIONS:
            raise InputError(f"distribution {self.kind!r}; use one of {', '.join(DISTRIBUTIONS)}")
        if isinstance(self.k, Mapping):
            object.__setattr__(self, "k", dict(self.k))
            values = list(self.k.values())
        elif isinstance(self.k, Sequence) and not isinstance(self.k, str):
            object.__setattr__(self, "k", tuple(self.k))
            values = list(self.k)
        else:
            values = [self.k]
        for v in values:
            if isinstance(v, bool) or not isinstance(v, int | float) or not (
                math.isfinite(v) and v > 0
            ):
                raise InputError(f"k (Δ = k σ) must be a finite number > 0, got {v!r}")

    def __hash__(self) -> int:
        k = tuple(sorted(self.k.items())) if isinstance(self.k, dict) else self.k
        return hash((self.kind, k))

    def describe(self) -> str:
        """``normal, Δ = 3σ`` and the like, for reprs and reports."""
        if self.kind == "uniform":
            return "uniform on ±Δ"
        k = self.k if isinstance(self.k, int | float) else "k_j"
        what = "normal" if self.kind == "normal" else "normal truncated at ±Δ"
        return f"{what}, Δ = {k}σ"

    def k_values(self, names: Sequence[str] | int) -> NDArray[np.float64]:
        """``k`` of each variable (``names``, or their number when ``k`` is not a mapping)."""
        l = names if isinstance(names, int) else len(names)
        if isinstance(self.k, dict):
            if isinstance(names, int):
                raise InputError("k is given by name: pass the variable names")
            bad = [n for n in self.k if n not in names]
            if bad:
                raise InputError(f"k: unknown variable {bad[0]!r}; variables are {list(names)}")
            return np.array([float(self.k.get(n, 3.0)) for n in names])
        if isinstance(self.k, tuple):
            if len(self.k) != l:
                raise InputError(f"k has {len(self.k)} entries for {l} variables")
            return np.array(self.k, dtype=float)
        return np.full(l, float(self.k))

    def sigma(self, tolerances, names: Sequence[str] | None = None) -> NDArray[np.float64]:
        """``σ_j = Δ_j / k_j`` of the (untruncated) normal; ``Δ_j/√3`` for ``uniform``."""
        d = np.asarray(tolerances, dtype=float)
        if self.kind == "uniform":
            return d / math.sqrt(3.0)
        return d / self.k_values(names if names is not None else d.size)

    def variance(self, tolerances, names: Sequence[str] | None = None) -> NDArray[np.float64]:
        """The variance of each error (truncation included)."""
        d = np.asarray(tolerances, dtype=float)
        if self.kind == "uniform":
            return d**2 / 3.0
        k = self.k_values(names if names is not None else d.size)
        s2 = (d / k) ** 2
        if self.kind == "normal":
            return s2
        from scipy.special import ndtr

        phi = np.exp(-0.5 * k**2) / math.sqrt(2 * math.pi)
        return s2 * (1.0 - 2.0 * k * phi / (2.0 * ndtr(k) - 1.0))

    def proxy_factor(self, names: Sequence[str] | int) -> NDArray[np.float64]:
        """``g_j`` with ``N(0, g_j Δ_j²)`` the Gaussian whose rate mechtol reports (exact
        for normal, an upper bound for the others: docs/statistical.md)."""
        if self.kind == "uniform":
            l = names if isinstance(names, int) else len(names)
            return np.full(l, UNIFORM_PROXY)
        return 1.0 / self.k_values(names) ** 2

    def to_dict(self) -> dict[str, object]:
        """Plain-JSON form."""
        k = self.k if not isinstance(self.k, tuple) else list(self.k)
        return {"kind": self.kind, "k": None if self.kind == "uniform" else k}
