"""Robots drawn once and judged again: the same sample for every table near a reference.

A Monte Carlo robot is a fixed standardised draw ``w`` (one row of
:func:`~mechtol.tolerancing.validation.monte_carlo`'s, in its order): built to a table ``Δ``
its errors are ``δ = w ⊙ Δ / k`` (``w ⊙ Δ`` for uniform errors).  For every table between
``Δ0`` and ``Δhi`` (elementwise) the error of one (pose, block) obeys

    ‖N δ(Δ)‖ ≤ ‖N δ(Δ0)‖ + Σ_i (Δhi − Δ0)_i / k_i · |w_i| ‖N e_i‖,

so a robot whose every (pose, block) keeps that bound within 1 cannot fail for any of them:
:class:`RobotSample` keeps only the other (robot, pose, block) triples, with their errors, and
counts the failing robots of a table in that range over them alone — exactly the count of the
whole sample, at the cost of the few robots near failure.  The rounding of a statistical
table (:mod:`.grow`) tries each step up of each tolerance this way.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..._blas import one_blas_thread
from ..problem import ToleranceProblem
from .distributions import ErrorDistribution
from .rate import block_rows

__all__ = ["RobotSample"]

_ROWS = 4096  # robots screened at once: (rows, poses, outputs) stays a few MB


def _near(E: NDArray, reach: NDArray, poses: int) -> tuple[NDArray, NDArray]:
    """``(hit, E)``: the (robot, pose) pairs whose error can exceed 1 within the range
    (``reach`` added to the norm), from the component-major errors ``E`` (m, r · poses)."""
    e = np.square(E[:, :poses])
    for c in range(1, E.shape[1] // poses):
        e += np.square(E[:, c * poses : (c + 1) * poses])
    np.sqrt(e, out=e)
    e += reach
    return e > 1.0, E


@dataclass
class _Block:
    """The kept (robot, pose) pairs of one block of rows, with their current errors."""

    N: NDArray  # (l, poses, r): the block's normalised Jacobians, by column
    robot: NDArray  # (P,) index into the kept robots
    pose: NDArray  # (P,)
    E: NDArray  # (P, r) errors of the current table

    def moved(self, w: NDArray, cols: NDArray, dd: NDArray) -> NDArray:
        """The errors after the deviations' scales of ``cols`` grow by ``dd``."""
        out = self.E.copy()
        for c, step in zip(cols, dd):
            out += self.N[c][self.pose] * (w[self.robot, c] * step)[:, None]
        return out


class RobotSample:
    """``robots`` robots of ``distribution`` (seed ``seed``, the draws of
    :func:`~mechtol.tolerancing.validation.monte_carlo`), judged for tables ``Δ`` with
    ``start ≤ Δ ≤ high``; only those that can fail there are kept.

    Examples
    --------
    >>> import numpy as np
    >>> from mechtol import ToleranceProblem, monte_carlo
    >>> J = np.random.default_rng(1).normal(size=(20, 3, 4))
    >>> p = ToleranceProblem.of(J, 1.0)
    >>> t = np.full(4, 0.35)
    >>> s = RobotSample(p, t, 1.2 * t, "normal", robots=200_000)
    >>> mc = monte_carlo(p, 1.1 * t, samples=200_000, distribution="normal", rng=0)
    >>> s.failing(1.1 * t) == round(mc.reject_rate * 200_000)
    True
    """

    def __init__(self, problem: ToleranceProblem, start, high, distribution, *,
                 robots: int = 1_000_000, seed: int = 0) -> None:  # fmt: skip
        dist = distribution if isinstance(distribution, ErrorDistribution) else (
            ErrorDistribution(distribution))  # fmt: skip
        self.problem, self.distribution, self.robots = problem, dist, int(robots)
        self.start = np.asarray(start, float).copy()
        self.high = np.maximum(np.asarray(high, float), self.start)
        names = list(problem.names)
        self.k = dist.k_values(names) if dist.kind != "uniform" else np.ones(len(names))
        self.current = self.start.copy()
        M = problem.normalized
        rows = block_rows(problem)
        with one_blas_thread():  # the kept set must not depend on the thread count
            self.w, parts = self._screen([M[:, r, :] for r in rows], seed)
        self.blocks = [_Block(M[:, r, :].transpose(2, 0, 1).copy(), *p)
                       for r, p in zip(rows, parts)]  # fmt: skip

    def _draws(self, seed: int):
        from ..validation import CHUNK

        gen, l, kind = np.random.default_rng(seed), len(self.k), self.distribution.kind
        for start in range(0, self.robots, CHUNK):  # the chunks (and stream) of monte_carlo
            m = min(CHUNK, self.robots - start)
            if kind == "uniform":
                w = gen.random((m, l))
                w *= 2.0
                w -= 1.0
            elif kind == "truncnormal":
                from scipy.special import ndtr, ndtri

                p = ndtr(self.k)
                w = ndtri(gen.uniform(1.0 - p, p, size=(m, l)))
            else:
                w = gen.standard_normal((m, l))
            yield w

    def _screen(self, mats: list[NDArray], seed: int):
        scale0 = self.start / self.k
        grow = (self.high - self.start) / self.k
        reach = [(np.linalg.norm(N, axis=1) * grow).T.copy() for N in mats]  # (l, poses)
        # component-major columns: each component's (m, poses) block is contiguous
        flat = [N.transpose(1, 0, 2).reshape(-1, N.shape[2]).T.copy() for N in mats]
        kept_w, pairs = [], [([], [], []) for _ in mats]
        base = 0
        for chunk in self._draws(seed):
            for i in range(0, len(chunk), _ROWS):
                w = chunk[i : i + _ROWS]
                x = w * scale0
                aw = np.abs(w)
                near = np.zeros(len(w), bool)
                found = []
                for N, F, R in zip(mats, flat, reach):
                    found.append(_near(x @ F, aw @ R, N.shape[0]))
                    near |= found[-1][0].any(axis=1)
                idx = np.flatnonzero(near)
                new = base + np.arange(idx.size)
                kept_w.append(w[idx])
                for (hit, E), (rb, pb, eb) in zip(found, pairs):
                    r, k = np.nonzero(hit[idx])
                    rb.append(new[r])
                    pb.append(k)
                    K = hit.shape[1]
                    eb.append(np.stack([E[idx[r], c * K + k] for c in range(E.shape[1] // K)],
                                       axis=1))  # fmt: skip
                base += idx.size
        l = len(self.k)
        W = np.concatenate(kept_w) if kept_w else np.zeros((0, l))
        out = [(np.concatenate(rb).astype(np.intp), np.concatenate(pb).astype(np.intp),
                np.concatenate(eb)) for rb, pb, eb in pairs]  # fmt: skip
        return W, out

    @property
    def kept(self) -> int:
        """Robots that can fail in the range (the others never do)."""
        return len(self.w)

    per: str = "robot"  # what a count counts: failing robots, or the worst pose's failures

    def _bad(self, errors: list[NDArray]) -> NDArray:
        fail = np.zeros(self.kept, bool)
        for b, E in zip(self.blocks, errors):
            fail[b.robot[(E * E).sum(axis=1) > 1.0]] = True
        return fail

    def _count(self, errors: list[NDArray]) -> int:
        """Failing robots, or (``per = "pose"``) the most robots failing at one pose."""
        if self.per == "robot":
            return int(self._bad(errors).sum())
        poses = len(self.problem.poses)
        keys = [b.robot[bad] * poses + b.pose[bad] for b, E in zip(self.blocks, errors)
                for bad in [(E * E).sum(axis=1) > 1.0]]  # fmt: skip
        pairs = np.unique(np.concatenate(keys)) if keys else np.zeros(0, np.intp)
        return int(np.bincount(pairs % poses, minlength=poses).max(initial=0))

    def _check(self, table: NDArray) -> None:
        if np.any(table < self.start * (1 - 1e-12)) or np.any(table > self.high * (1 + 1e-12)):
            raise ValueError("the table leaves the sample's range")

    def failing(self, table=None) -> int:
        """Robots (of all ``robots``) that fail at one pose or more with ``table`` (the
        current one by default); with ``per = "pose"``, the most that fail at one pose."""
        if table is None:
            return self._count([b.E for b in self.blocks])
        t = np.asarray(table, float)
        self._check(t)
        cols = np.arange(len(t))
        dd = (t - self.current) / self.k
        return self._count([b.moved(self.w, cols, dd) for b in self.blocks])

    def trial(self, cols: NDArray, values: NDArray) -> tuple[int, list[NDArray]]:
        """Failing robots when the tolerances ``cols`` take ``values`` (the others as now),
        and the errors that :meth:`accept` keeps."""
        t = self.current.copy()
        t[cols] = values
        self._check(t)
        dd = (np.asarray(values, float) - self.current[cols]) / self.k[cols]
        errors = [b.moved(self.w, cols, dd) for b in self.blocks]
        return self._count(errors), errors

    def accept(self, cols: NDArray, values: NDArray, errors: list[NDArray]) -> None:
        """Make :meth:`trial`'s table the current one."""
        self.current[cols] = values
        for b, E in zip(self.blocks, errors):
            b.E = E
