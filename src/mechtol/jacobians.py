"""Numerical sensitivity Jacobians and the check of an analytic one against them.

Central differences use the step ``h_j = eps**(1/3) * max(|x_j|, 1)``: the
truncation error is O(h²) and the rounding error O(eps/h), and this step
balances the two (error ~ eps**(2/3) ≈ 4e-11 relative).  The complex step
``Im f(x + i h e_j) / h`` with ``h = 1e-30`` has no subtraction, hence no
rounding error, but needs a performance function written for complex input.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from .errors import InputError

__all__ = ["FiniteDifference", "JacobianCheck", "numerical_jacobian"]

FiniteDifference = Literal["central", "complex"]

_CENTRAL_STEP = np.finfo(float).eps ** (1.0 / 3.0)
_COMPLEX_STEP = 1e-30


def numerical_jacobian(
    fun: Callable[[NDArray], NDArray],
    x: NDArray[np.float64],
    *,
    method: FiniteDifference = "central",
) -> NDArray[np.float64]:
    """Jacobian of ``fun`` (returning an array of shape ``(k, n)``) at ``x``.

    Parameters
    ----------
    fun : callable
        ``fun(x) -> (k, n)``, vectorised over poses.
    x : ndarray, shape (l,)
        Point of evaluation.
    method : {"central", "complex"}
        Central differences, or the complex step (``fun`` must accept complex ``x``).

    Returns
    -------
    ndarray, shape (k, n, l)
    """
    x = np.asarray(x, dtype=float)
    cols = []
    if method == "central":
        for j in range(x.size):
            h = _CENTRAL_STEP * max(abs(x[j]), 1.0)
            e = np.zeros_like(x)
            e[j] = h
            cols.append((np.asarray(fun(x + e)) - np.asarray(fun(x - e))) / (2.0 * h))
    elif method == "complex":
        for j in range(x.size):
            e = np.zeros(x.size, dtype=complex)
            e[j] = 1j * _COMPLEX_STEP
            val = np.asarray(fun(x + e))
            if not np.iscomplexobj(val):
                raise InputError(
                    "the complex-step Jacobian needs a performance function that keeps "
                    "complex input complex; use method='central'"
                )
            cols.append(val.imag / _COMPLEX_STEP)
    else:
        raise InputError(f"unknown finite-difference method {method!r}; use 'central' or 'complex'")
    if not cols:
        return np.zeros((*np.shape(fun(x)), 0))
    return np.stack(cols, axis=-1).astype(float)


@dataclass(frozen=True)
class JacobianCheck:
    """How an analytic sensitivity Jacobian compares with a numerical one.

    Attributes
    ----------
    max_abs_error : float
        Largest entry-wise difference.
    max_rel_error : float
        ``max_abs_error`` divided by the largest entry of the numerical Jacobian.
    worst : tuple of str
        ``(pose, output, variable)`` of the largest difference.
    passed : bool
        ``max_rel_error <= rtol`` or ``max_abs_error <= atol``.
    rtol, atol : float
        Tolerances of the check.
    """

    max_abs_error: float
    max_rel_error: float
    worst: tuple[str, str, str]
    passed: bool
    rtol: float
    atol: float

    def __repr__(self) -> str:
        verdict = "passed" if self.passed else "FAILED"
        return (
            f"JacobianCheck({verdict}: max abs error {self.max_abs_error:.3g}, "
            f"max rel error {self.max_rel_error:.3g} at pose {self.worst[0]}, "
            f"output {self.worst[1]}, variable {self.worst[2]})"
        )

    def to_dict(self) -> dict[str, object]:
        """Plain-JSON form."""
        return {
            "max_abs_error": self.max_abs_error,
            "max_rel_error": self.max_rel_error,
            "worst": list(self.worst),
            "passed": self.passed,
            "rtol": self.rtol,
            "atol": self.atol,
        }
