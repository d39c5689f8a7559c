"""Pure ndarray kernels: batched singular values and robustness indices.

Every function works on stacks of matrices with arbitrary leading dimensions,
e.g. ``(designs, poses, n, l)``, so that thousands of poses and candidate
designs are handled by one LAPACK call instead of a Python loop.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "rank_tolerance",
    "robustness_indices",
    "singular_values",
    "stacked_robustness_indices",
    "stacked_singular_values",
]


def rank_tolerance(sigma_max: NDArray, shape: tuple[int, int]) -> NDArray:
    """Singular values at or below this are treated as zero (numpy ``matrix_rank`` rule)."""
    return sigma_max * max(shape) * np.finfo(float).eps


def singular_values(J: NDArray) -> NDArray:
    """Singular values of each ``(n, l)`` matrix in ``J``, largest first.

    Shape ``(..., min(n, l))``.
    """
    return np.linalg.svd(J, compute_uv=False)


def _indices_from_sigma(s: NDArray, shape: tuple[int, int]) -> tuple[NDArray, NDArray]:
    ri2 = s[..., 0]
    smin = s[..., -1]
    singular = smin <= rank_tolerance(ri2, shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        ri1 = np.where(singular, np.inf, ri2 / np.where(singular, 1.0, smin))
    return ri1, ri2


def robustness_indices(J: NDArray) -> tuple[NDArray, NDArray]:
    """RI1 = σmax/σmin (Caro 2005, eq. 4) and RI2 = σmax (eq. 5) of each matrix in ``J``.

    RI1 is ``inf`` for a rank-deficient matrix (never a division by zero).
    """
    J = np.asarray(J, dtype=float)
    return _indices_from_sigma(singular_values(J), J.shape[-2:])


def stacked_singular_values(J: NDArray) -> NDArray:
    """Singular values of the pose-stacked Jacobian (Caro 2005, eq. 10).

    ``J`` has shape ``(..., k, n, l)``; the stacked matrix ``[J_1; …; J_k]`` has
    the same singular values as ``sqrt(eig(Σ_i J_iᵀ J_i))``, which costs one
    ``l × l`` eigenproblem however many poses there are.
    """
    J = np.asarray(J, dtype=float)
    gram = np.einsum("...kni,...knj->...ij", J, J)
    w = np.linalg.eigvalsh(gram)[..., ::-1]
    return np.sqrt(np.clip(w, 0.0, None))


def stacked_robustness_indices(J: NDArray) -> tuple[NDArray, NDArray]:
    """Global RI1 and RI2 of the pose-stacked Jacobian, for ``J`` of shape ``(..., k, n, l)``."""
    J = np.asarray(J, dtype=float)
    k, n, l = J.shape[-3:]
    s = stacked_singular_values(J)[..., : min(k * n, l)]
    # eigvalsh of the Gram matrix squares the condition number, so its zero test is sqrt(eps)-scaled
    ri2 = s[..., 0]
    smin = s[..., -1]
    singular = smin <= ri2 * np.sqrt(max(k * n, l) * np.finfo(float).eps)
    with np.errstate(divide="ignore", invalid="ignore"):
        ri1 = np.where(singular, np.inf, ri2 / np.where(singular, 1.0, smin))
    return ri1, ri2
