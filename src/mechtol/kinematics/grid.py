"""Many manufactured chains at the same poses: the forward model over a (design, pose) grid.

A Monte Carlo of the full model evaluates ``m`` perturbed parameter sets at the same ``k``
poses.  Sweeping the ``m · k`` pairs as independent rows repeats work that depends on only
one of the two: the trigonometry of a joint angle ``q + p + δ`` is split by the addition
formulas into ``cos/sin(q)`` per pose and ``cos/sin(p + δ)`` per design, and every
coordinate is a ``(m or 1, k or 1)`` array that broadcasts, so the transforms before the
first joint cost ``m`` operations, not ``m · k``.  Components are kept as separate arrays
(structure of arrays) and the grid is swept in slices that stay in cache.
"""

from __future__ import annotations

import os
from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

__all__ = ["forward_grid"]

THREADS = min(2, os.cpu_count() or 1)  # slices of one grid evaluated at once
_COORD = {(1.0, 0.0, 0.0): 0, (0.0, 1.0, 0.0): 1, (0.0, 0.0, 1.0): 2}


def forward_grid(
    chain, q: NDArray, designs: Mapping[str, NDArray], rotation: bool = False
) -> tuple[NDArray, NDArray | None]:
    """Tool position ``(m, k, 3)`` (and rotation ``(m, k, 3, 3)``) of ``m`` parameter sets
    at ``k`` poses; ``designs`` maps parameter names to ``(m,)`` values (the others keep the
    chain's).  The same numbers as ``chain.pose`` on the ``m · k`` rows.

    Examples
    --------
    >>> import numpy as np
    >>> from mechtol.kinematics.robots import robot
    >>> arm = robot("puma560")
    >>> q = np.random.default_rng(0).uniform(-1, 1, (4, 6))
    >>> p, _ = forward_grid(arm, q, {"a2": np.array([0.43, 0.44])})
    >>> ref = arm.forward(np.tile(q, (2, 1)), {"a2": np.repeat([0.43, 0.44], 4)})
    >>> bool(np.allclose(p.reshape(-1, 3), ref, rtol=0, atol=1e-15))
    True
    """
    q = np.asarray(q, dtype=float)
    m = len(next(iter(designs.values()))) if designs else 1
    chain._check_names(list(designs))
    if any(tuple(map(float, t.axis)) not in _COORD for t in chain.transforms):
        return _general(chain, q, designs, m, rotation)
    k = len(q)
    step = max(1, 16_384 // max(k, 1))  # designs per slice: m·k ≈ 16k stays in cache
    P = np.empty((m, k, 3))
    R = np.empty((m, k, 3, 3)) if rotation else None
    trig = {j: (np.cos(q[:, j])[None], np.sin(q[:, j])[None]) for j in range(chain.dof)}

    def one(a: int) -> None:
        sl = {n: np.asarray(v, float)[a : a + step, None] for n, v in designs.items()}
        o, cols = _sweep(chain, q, sl, trig)
        shape = (min(step, m - a), k)
        for c in range(3):
            P[a : a + step, :, c] = np.broadcast_to(o[c], shape)
            if rotation:
                for r in range(3):
                    R[a : a + step, :, r, c] = np.broadcast_to(cols[c][r], shape)

    starts = range(0, m, step)
    if len(starts) < 4 or THREADS < 2:
        for a in starts:
            one(a)
    else:  # numpy releases the GIL inside each operation: slices run side by side
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(THREADS) as ex:
            list(ex.map(one, starts))
    return P, R


def _sweep(chain, q, designs, trig):
    """Base to tip on broadcastable component arrays: origin ``o[3]``, frame ``cols[3][3]``."""
    one, zero = np.ones((1, 1)), np.zeros((1, 1))
    cols = [[one, zero, zero], [zero, one, zero], [zero, zero, one]]
    o = [zero, zero, zero]
    for t in chain.transforms:
        c = _COORD[tuple(map(float, t.axis))]
        v = _value(chain, t, designs)
        if t.kind == "T":
            if t.joint is not None:
                v = v + q[None, :, t.joint]
            u = cols[c]
            o = [o[r] + v * u[r] for r in range(3)]
            continue
        cs, sn = np.cos(v), np.sin(v)
        if t.joint is not None:  # cos(p + q) by the addition formulas: q's trig per pose
            cq, sq = trig[t.joint]
            cs, sn = cs * cq - sn * sq, sn * cq + cs * sq
        i, j = (c + 1) % 3, (c + 2) % 3
        ci, cj = cols[i], cols[j]
        cols[i] = [cs * ci[r] + sn * cj[r] for r in range(3)]
        cols[j] = [cs * cj[r] - sn * ci[r] for r in range(3)]
    return o, cols


def _value(chain, t, designs) -> NDArray:
    if t.parameter is None:
        return np.zeros((1, 1))
    if t.parameter in designs:
        return designs[t.parameter]
    return np.full((1, 1), float(chain.values[t.parameter]))


def _general(chain, q, designs, m, rotation):
    """Arbitrary joint axes: the row sweep on the ``m · k`` pairs."""
    k = len(q)
    over = {n: np.repeat(np.asarray(v, float), k) for n, v in designs.items()}
    p, R = chain.pose(np.tile(q, (m, 1)), over)
    return p.reshape(m, k, 3), R.reshape(m, k, 3, 3) if rotation else None
