"""The worst corner of a sensitivity whose columns come in nearly parallel groups: a
closed loop's tolerances of one leg enter one closure row, so their columns of
``M = −A⁻¹ G`` are parallel (``A⁻¹``'s column of that row, scaled): 42 tolerances of a
hexapod are 6 directions, a search of 2⁶ corners instead of an angular sweep of 42.

Each group's columns are split into the part along the group's direction ``a`` and the
rest ``R``; ``max_s ‖M (s∘Δ)‖ ≤ max_σ ‖Σ_g σ_g ρ_g a_g‖ + ‖ |R| Δ ‖`` with
``ρ_g = Σ_j |c_j| Δ_j`` (the scalars ``Σ_j c_j s_j Δ_j`` fill ``[−ρ_g, ρ_g]`` and the norm
is convex, so its maximum is at their ends) — exact when the columns are parallel, and
above the exact value by at most ``‖ |R| Δ ‖`` otherwise, for any grouping.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .bounds import BRUTE_FORCE_UP_TO, half_corners

__all__ = ["closure_groups", "grouped_worst"]

_CHUNK = 1 << 18  # floats per corner block


def closure_groups(G: NDArray, M: NDArray | None = None) -> tuple[NDArray, ...] | None:
    """The tolerances grouped by the one closure row each enters (``∂g/∂y`` at a pose,
    ``(nX, ny)``); a tolerance entering several rows (or none) is a group of its own,
    unless ``M`` (the performance's sensitivity there, ``(n, ny)``) shows that the columns
    entering the same rows are parallel (to 1e-6: a platform's leg whose passive joints
    absorb every motion but one).  None when grouping would not reduce the columns to a few
    (brute-force) corners.  Any grouping gives a valid bound: a column only nearly in one row
    costs tightness only."""
    used = np.abs(G) > 1e-12 * np.abs(G).max(axis=0, initial=0.0)  # (nX, ny)
    groups: list[NDArray] = []
    for block in _blocks(used):
        if len(block) > 1 and _parallel(M, block):
            groups.append(np.array(block))
            continue
        keys: dict[tuple, list[int]] = {}
        for j in block:
            r = tuple(np.flatnonzero(used[:, j]))
            keys.setdefault(r if len(r) == 1 else ("own", j), []).append(j)
        groups += [np.array(v) for v in keys.values()]
    groups = tuple(groups)
    if len(groups) >= used.shape[1] or len(groups) > BRUTE_FORCE_UP_TO:
        return None
    return groups


def _blocks(used: NDArray) -> list[list[int]]:
    """The columns of ``used`` (rows × columns) by the connected sets of rows they enter
    (two columns sharing a row are in one block), in the order of their first column."""
    n, found = used.shape[1], {}
    for j in range(n):
        found[j] = j
    def root(j):
        while found[j] != j:
            found[j] = found[found[j]]
            j = found[j]
        return j
    for r in range(used.shape[0]):
        cols = np.flatnonzero(used[r])
        for j in cols[1:]:
            found[root(int(j))] = root(int(cols[0]))
    out: dict[int, list[int]] = {}
    for j in range(n):
        out.setdefault(root(j), []).append(j)
    return list(out.values())


def _parallel(M: NDArray | None, cols: list[int]) -> bool:
    """Whether the columns ``cols`` of ``M`` are parallel to 1e-6 (zero columns are)."""
    if M is None:
        return False
    A = M[:, cols]
    norms = np.linalg.norm(A, axis=0)
    top = int(np.argmax(norms))
    if norms[top] == 0:
        return True
    a = A[:, top] / norms[top]
    rest = A - np.outer(a, a @ A)
    return bool(np.all(np.linalg.norm(rest, axis=0) <= 1e-6 * norms[top]))


def grouped_worst(M: NDArray, d: NDArray, groups: tuple[NDArray, ...]) -> NDArray:
    """An upper bound of ``max_s ‖M (s∘Δ)‖`` for each ``M`` ``(K, n, l)``, exact where
    each group's columns are parallel (see the module): ``(K,)``.  Each group's direction
    is its largest column (``‖M_j‖ Δ_j``).  Every sum is taken term by term in a fixed
    order (no matrix products, whose rounding depends on the batch's size and layout), so
    a matrix's bound is the same bit for bit in any batch."""
    K, n, _ = M.shape
    gens = np.empty((len(groups), K, n))
    rest = np.zeros((K, n))
    with np.errstate(invalid="ignore", over="ignore"):  # an infinite entry: see the end
        _generators(M, d, groups, gens, rest)
    S = half_corners(len(groups)).astype(float)  # (C, g): one of each ± pair
    top = np.empty(K)
    step = max(1, _CHUNK // (n * len(S)))  # bounded memory: 14 groups are 8,192 corners
    for k in range(0, K, step):
        E = [_sum(gens[g][k : k + step, i, None] * S[:, g] for g in range(len(groups)))
             for i in range(n)]  # fmt: skip
        top[k : k + step] = np.sqrt(np.max(_sum(e * e for e in E), axis=1))
    out = top + np.sqrt(_sum(rest[:, i] * rest[:, i] for i in range(n)))
    return np.where(np.isnan(out), np.inf, out)  # an infinite entry: no bound, not NaN


def _generators(M, d, groups, gens, rest) -> None:
    """Each group's generator ``ρ_g a_g`` into ``gens[g]``; the rests' ``|R| Δ`` added into
    ``rest``."""
    n = M.shape[1]
    for g, cols in enumerate(groups):
        Mg, dg = M[..., cols], d[cols]
        top = np.argmax(_norms(Mg) * dg, axis=1)
        a = np.take_along_axis(Mg, top[:, None, None], axis=2)[..., 0]  # (K, n)
        aa = _sum(a[:, i] * a[:, i] for i in range(n))
        c = _sum(a[:, i, None] * Mg[:, i] for i in range(n)) / np.where(aa > 0, aa, 1.0)[:, None]
        R = Mg - a[..., None] * c[:, None, :]
        rest += _sum(np.abs(R[..., j]) * dg[j] for j in range(len(cols)))
        gens[g] = a * _sum(np.abs(c[:, j]) * dg[j] for j in range(len(cols)))[:, None]


def _sum(terms):
    """The terms added in order (elementwise: the same bits in any batch)."""
    it = iter(terms)
    out = next(it).copy()
    for t in it:
        out += t
    return out


def _norms(Mg: NDArray) -> NDArray:
    """The columns' Euclidean norms ``(K, k)`` of ``Mg`` ``(K, n, k)``, term by term."""
    return np.sqrt(_sum(Mg[:, i] * Mg[:, i] for i in range(Mg.shape[1])))
