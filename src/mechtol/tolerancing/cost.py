"""Manufacturing cost models of a tolerance: one formula for numbers and for the solver."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError

__all__ = ["CostModel"]


@dataclass(frozen=True)
class CostModel:
    """Manufacturing cost of a tolerance, per variable (arrays broadcast over variables).

    ``reciprocal``: ``a + b/Δ``; ``exponential``: ``a e^(-bΔ)``; ``power``: ``a Δ^(-b)``
    (Δ in SI units; ``b`` in the matching unit).  ``b`` must be finite and > 0; ``a`` finite,
    and > 0 for the exponential and power models (with ``a = 0`` they cost nothing), ≥ 0 for
    the reciprocal one.
    """

    model: Literal["reciprocal", "exponential", "power"]
    a: float | tuple[float, ...] = 1.0
    b: float | tuple[float, ...] = 1.0

    def __post_init__(self) -> None:
        if self.model not in ("reciprocal", "exponential", "power"):
            raise InputError(f"cost model {self.model!r}; use reciprocal, exponential or power")
        try:
            a, b = np.asarray(self.a, dtype=float), np.asarray(self.b, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"cost coefficients must be numbers, got a={self.a!r}, "
                             f"b={self.b!r}") from None  # fmt: skip
        if not np.all(np.isfinite(b)) or np.any(b <= 0):
            raise InputError(f"cost coefficient b must be finite and > 0, got {self.b!r}")
        low_ok = np.all(a >= 0) if self.model == "reciprocal" else np.all(a > 0)
        if not np.all(np.isfinite(a)) or not low_ok:
            need = ">= 0" if self.model == "reciprocal" else "> 0"
            raise InputError(f"cost coefficient a of the {self.model} model must be finite and "
                             f"{need}, got {self.a!r}")  # fmt: skip

    def coefficients(self, l: int) -> tuple[NDArray, NDArray]:
        """``a`` and ``b`` broadcast to ``l`` variables."""
        try:
            return (np.broadcast_to(np.asarray(self.a, float), (l,)),
                    np.broadcast_to(np.asarray(self.b, float), (l,)))  # fmt: skip
        except ValueError:
            raise InputError(
                f"cost coefficients a={self.a!r}, b={self.b!r} do not fit {l} variables"
            ) from None

    def terms(self, tolerances, ops=None):
        """Cost of each tolerance (the one formula of the models): numbers by default, or an
        expression when ``ops`` gives ``multiply``, ``inv``, ``exp`` and ``power`` of another
        algebra (the solver's)."""
        d = tolerances
        a, b = self.coefficients(int(np.size(d)) if ops is None else d.size)
        numeric = (np.multiply, np.reciprocal, np.exp, np.power)
        mul, inv, exp, power = numeric if ops is None else ops
        d = np.asarray(d, dtype=float) if ops is None else d
        if self.model == "reciprocal":
            return a + mul(b, inv(d))
        if self.model == "exponential":
            return mul(a, exp(mul(-b, d)))
        return mul(a, power(d, -b))

    def rescaled(self, C: float) -> CostModel:
        """The same cost as a function of ``Δ / C``: ``rescaled(C).terms(Δ / C) == terms(Δ)``."""
        a, b = (np.asarray(self.a, float), np.asarray(self.b, float))
        if self.model == "reciprocal":
            a, b = a, b / C
        elif self.model == "exponential":
            a, b = a, b * C
        else:
            with np.errstate(over="ignore"):
                a, b = a * float(C) ** (-b), b
        if not np.all(np.isfinite(a)) or not np.all(np.isfinite(b)):
            raise InputError(f"the {self.model} cost with b = {self.b!r} overflows at the scale "
                             f"of the tolerances (C = {C:g}): b is an exponent of a few units "
                             "(a power model) or a rate in 1/m or 1/rad (exponential)")  # fmt: skip
        return CostModel(self.model, tuple(np.atleast_1d(a)), tuple(np.atleast_1d(b)))

    def cost(self, tolerances: NDArray) -> float:
        """Total cost of a box."""
        return float(np.sum(self.terms(np.asarray(tolerances, dtype=float))))


