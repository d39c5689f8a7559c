"""A serial chain's Jacobian over a sub-box, enclosed exactly in the joints' cosines and sines.

Each joint acts in one transform, so along joint ``i`` alone (the others fixed) the tool
position and every column of its Jacobian in the geometric parameters are
``a + b cos τ + c sin τ`` with ``τ = q_i − c_i`` (a rotation matrix is affine in its cosine
and sine), or ``a + b τ`` for a prismatic joint: ``J`` is *multi-affine* in the points
``u_i = (cos τ_i, sin τ_i)``.  For ``|τ| ≤ r < π`` the arc of ``u_i`` lies in the
trapezoid whose corners are its two ends and the two points where the tangent at ``τ = 0``
meets the tangents at the ends, ``(1, ±tan(r/2))``.  At those four points the affine
function takes the values

    f(−r),  f(r),  f(0) ± (f(r) − f(−r)) / (4 cos²(r/2))                    (eq. 3)

(``a + b + c tan(r/2)`` with ``b, c`` from the samples at ``−r, 0, r``: no cancellation).
``(u, δ) ↦ ‖W J(u) δ‖`` is convex in each ``u_i`` and in ``δ``, so its maximum over the
trapezoids and the tolerance box is at one of the ``4^d`` products of their corners
(``2`` for a prismatic joint) and a corner of the box:

    max_B max_δ ‖W J(q) δ‖ ≤ max over the corner products v of max_s ‖W J(v) (s∘Δ)‖   (eq. 4)

Nothing of the joints is left to a remainder (eq. 2's ``N`` and ``T``); the only slack is
the trapezoid's, ``1/cos(r/2) − 1`` of each joint's change (0.5 % at r = 0.2 rad).  A
KUKA KR 6 R900 sub-box of a quarter of its 6-D front work-cell region is bounded 1.9 % above
its samples, where eq. 2 is 103 % above; at an eighth, 0.4 % against 15 %.

Two refinements cut the slack where it costs sub-boxes:

* A wide joint gets a polygon of ``k`` tangent sides (up to 4, :data:`ARC_SPAN`): the arc's
  ends and ``k`` points ``(cos φ, sin φ) / cos(r/k)``, slack ``1/cos(r/k) − 1`` (a quarter of
  the trapezoid's at ``k = 4``) for ``k + 2`` corners where halving the joint doubles the
  sub-boxes.
* The chain's first varying joint, when revolute and the weighted norm is unchanged by
  turning about its axis: the Jacobian is turned back by that joint's rotation, ``R(u, τ)ᵀ
  W J`` (same norms).  Every column of a variable after the joint no longer depends on it;
  those before it (a base's) change as a rigid turn of the error, still affine in ``cos τ,
  sin τ``.  So only they carry that joint's slack.  (On the KR 6 with its base toleranced,
  its first joint was a third of all splits.)
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from .bounds import (
    _INFLATE,
    ROUNDING,
    BoxBatch,
    ChainBounds,
    _jacobians,
    evaluate_boxes,
    worst_corners,
    zonotope_radius,
)

__all__ = ["ARC_JOINTS", "ARC_LIMIT", "arc_upper", "evaluate_chain_boxes"]

#: Half-widths (rad) up to which a revolute joint is enclosed by eq. 3 (the trapezoid's
#: slack 1/cos(r/2) − 1 is 41 % at π/2 and unbounded at π).
ARC_LIMIT = 0.6 * np.pi
#: Varying joints up to which eq. 4 is used (its 4^d … 6^d corner searches: up to 46,656 per
#: sub-box at 6).
ARC_JOINTS = 6
#: Half the arc between two tangent points of a joint's polygon (rad), as far as 2 … 4 sides
#: reach: its slack ``1/cos(r/k) − 1`` is then at most 0.125 % (eq. 3 with ``k`` sides).
ARC_SPAN = 0.05
_FLOATS = 1 << 22  # floats of vertex matrices per step (32 MiB): bounded memory
_SLICE = 1 << 18  # floats of them whose cheap bounds are taken at once (2 MiB)
_TINY = 1e-6  # half-widths (rad) below which a polygon gains nothing on the trapezoid


def _grid(rev: NDArray[np.bool_]) -> NDArray:
    """Offsets ``(k, d)`` in half-widths: ``−1, 0, 1`` for a revolute joint, ``−1, 1`` for
    a prismatic one (affine: its ends are exact)."""
    axes = [np.array([-1.0, 0.0, 1.0]) if r else np.array([-1.0, 1.0]) for r in rev]
    if not axes:
        return np.zeros((1, 0))
    return np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, len(axes))


def _corner_values(T: NDArray, r: NDArray, rev: NDArray[np.bool_],
                   sides: NDArray | None = None) -> NDArray:  # fmt: skip
    """Eq. 3 along every joint: ``T`` ``(m, 3|2, …, n, l)`` sampled at the offsets of
    :func:`_grid` becomes the values at the trapezoids' corners (a prismatic joint's ends
    stay); with
    ``sides[a] = k > 2``, at the corners of the polygon of ``k`` tangent sides
    (:func:`_polygon`)."""
    m = len(T)
    for a, revolute in enumerate(rev):
        if not revolute:
            continue
        T = np.moveaxis(T, a + 1, 1)
        fm, f0, fp = T[:, 0], T[:, 1], T[:, 2]
        k = 2 if sides is None else int(sides[a])
        if k == 2:
            c = (1.0 / (4.0 * np.cos(r[:, a] / 2) ** 2)).reshape((m,) + (1,) * (T.ndim - 2))
            D = c * (fp - fm)
            T = np.moveaxis(np.stack([fm, fp, f0 + D, f0 - D], axis=1), 1, a + 1)
            continue
        tiny = r[:, a] <= _TINY
        al, be = _polygon(np.where(tiny, 1.0, r[:, a]), k)
        # an arc too short for the polygon's formulas: the trapezoid's two corners, in turn
        trap = np.where(np.arange(k) % 2, -1.0, 1.0) / (2 * np.cos(r[:, a, None] / 2) ** 2)
        al[tiny], be[tiny] = 0.0, trap[tiny]
        shape = (m, k) + (1,) * (T.ndim - 2)
        even, odd = ((fp + fm) / 2 - f0)[:, None], ((fp - fm) / 2)[:, None]
        inner = f0[:, None] + even * al.reshape(shape) + odd * be.reshape(shape)
        T = np.moveaxis(np.concatenate([fm[:, None], fp[:, None], inner], axis=1), 1, a + 1)
    return T


def _polygon(r: NDArray, k: int) -> tuple[NDArray, NDArray]:
    """The inner corners of the polygon about the arc ``|τ| ≤ r`` whose sides touch it at
    ``k + 1`` equally spaced points (its ends among them): ``k`` points ``ρ (cos φ, sin φ)``,
    ``φ = −r + (2i + 1) r/k``, ``ρ = 1/cos(r/k)`` (slack ``1/cos(r/k) − 1``), as the weights
    ``α, β`` ``(m, k)`` of ``f = f(0) + α ((f(r) + f(−r))/2 − f(0)) + β (f(r) − f(−r))/2``
    for ``f = a + b cos τ + c sin τ``: ``α = (1 − ρ cos φ)/(1 − cos r)``, ``β = ρ sin φ /
    sin r``, without cancellation."""
    r = r[:, None]
    phi = -r + (2 * np.arange(k) + 1) * r / k
    h = r / k
    rho = 1 / np.cos(h)
    one = 2 * np.sin((phi + h) / 2) * np.sin((phi - h) / 2) * rho  # 1 − cos φ / cos h
    return one / (2 * np.sin(r / 2) ** 2), rho * np.sin(phi) / np.sin(r)


def arc_upper(b: ChainBounds, lo: NDArray, hi: NDArray, enough: float | None = None) -> NDArray:
    """Eq. 4 on the sub-boxes ``[lo, hi]`` ``(m, dof)``: a rigorous upper bound of the worst
    weighted error over each (the full model's ``ρ``, the rounding margins included), ∞
    where a revolute half-width exceeds :data:`ARC_LIMIT` or more than :data:`ARC_JOINTS`
    joints vary.

    With ``enough``, a corner product whose cheap radius (:func:`zonotope_radius`) is within
    it is not searched exactly: its radius stands for it, so a sub-box bounded within
    ``enough`` gets a bound within ``enough``, not its tightest one.

    Examples
    --------
    >>> import numpy as np
    >>> from mechtol import robot
    >>> from mechtol.certification import Region
    >>> from mechtol.certification.bounds import ChainBounds
    >>> chain = robot("planar2r")
    >>> region = Region.of([[0, 0], [30, 60]], angle_unit="deg")
    >>> b = ChainBounds.build(chain, ["a1", "a2"], (0, 1), [1e-5, 1e-5], region)
    >>> up = arc_upper(b, region.lo[None], region.hi[None])[0]
    >>> exact = 1e-5 * np.sqrt(2 + 2 * np.cos(np.pi / 6))  # δa1 + δa2 at q2 = 30°, an end
    >>> bool(exact <= up < exact * (1 + 1e-7))
    True
    """
    return _arc_bounds(b, lo, hi, enough, np.zeros(len(lo), int))[0]


def _arc_bounds(b: ChainBounds, lo: NDArray, hi: NDArray, enough: float | None,
                split: NDArray) -> tuple[NDArray, NDArray]:  # fmt: skip
    """:func:`arc_upper` and the joint each sub-box is best split along: its widest revolute
    joint beyond :data:`ARC_LIMIT`, else the one whose polygon adds most
    (:func:`_slack_split`), else ``split``."""
    var = list(b.varying)
    m = len(lo)
    c, r = (lo + hi) / 2, ((hi - lo) / 2)[:, var] * (1 + _INFLATE)  # eq. 2's widening
    rev = _revolute(b)
    out = np.full(m, np.inf)
    over = (r > ARC_LIMIT) & rev
    split = np.asarray(split, int).copy()
    wide = np.flatnonzero(over.any(axis=1))
    if wide.size:
        split[wide] = np.array(var)[np.argmax(np.where(over[wide], r[wide], -1.0), axis=1)]
    ok = ~np.any(over, axis=1) & (len(var) <= ARC_JOINTS)
    turn = _turning(b, lo[0]) if m else None
    grid = _grid(rev)
    per = _floats(b)
    n, l = len(b.rows), per // len(b.rows)
    sides = _sides(r[ok], rev, per)
    step = max(1, _FLOATS // (_products(sides, rev) * per))
    rows = np.flatnonzero(ok)
    for i in range(0, len(rows), step):
        k = rows[i : i + step]
        Q = np.repeat(c[k, None], len(grid), axis=1)
        Q[:, :, var] += grid[None] * r[k, None]
        A = _jacobians(b, Q.reshape(-1, c.shape[1]), first_only=True)
        if turn is not None:
            A = _turned(A, b, turn, (Q - c[k, None]).reshape(-1, c.shape[1]))
        T = A.reshape((len(k), *np.where(rev, 3, 2), n, l))
        split[k] = _slack_split(T, r[k], rev, b.corner_widths, split[k], (var, sides))
        M = _grouped(_corner_values(T, r[k], rev, sides), _steadiest(T))
        out[k] = _largest(M, b.corner_widths, enough, len(k)).reshape(len(k), -1).max(axis=1)
    upper = (out + b.remainder) * (1 + ROUNDING) + b.margin
    return upper, split


def corner_products(b: ChainBounds, lo: NDArray, hi: NDArray) -> int:
    """The most corner products eq. 4 takes for one of the sub-boxes ``[lo, hi]`` (1 without
    a varying joint): what a sub-box costs."""
    var = list(b.varying)
    if not var or not len(lo):
        return 1
    rev = _revolute(b)
    return _products(_sides(((hi - lo) / 2)[:, var], rev, _floats(b)), rev)


def _revolute(b: ChainBounds) -> NDArray[np.bool_]:
    """Whether each varying joint is revolute."""
    return np.array([b.chain.transforms[b.joint_ops[j]].kind == "R" for j in b.varying], bool)


def _floats(b: ChainBounds) -> int:
    """Floats of one corner product: rows × columns (the contributors with ``mix``)."""
    return len(b.rows) * (len(b.names) if b.mix is None else b.mix.shape[1])


def _products(sides: NDArray, rev: NDArray[np.bool_]) -> int:
    """Corner products of a sub-box: ``k + 2`` corners per revolute joint, 2 per prismatic."""
    return int(np.prod(np.where(rev, sides + 2, 2)))


def _sides(r: NDArray, rev: NDArray[np.bool_], per: int) -> NDArray:
    """Tangent sides of each joint's polygon (:func:`_polygon`): ``⌈r/ARC_SPAN⌉`` over the
    batch's half-widths ``r``, 2 (the trapezoid) to 4, fewer while a sub-box's corner
    products (``per`` floats each) would exceed ``_FLOATS``."""
    k = np.full(len(rev), 2)
    if len(r):
        k = np.clip(np.ceil(r.max(axis=0) / ARC_SPAN), 2, 4).astype(int)
    k[~rev] = 0
    while _products(k, rev) * per > _FLOATS and k.max() > 2:
        k[np.argmax(k)] -= 1
    return k


def _turning(b: ChainBounds, q: NDArray) -> tuple[int, NDArray] | None:
    """The transform of the chain's first varying joint and its axis (base frame), when that
    joint is revolute and the weighted norm does not change under a rotation about it; else
    ``None``.  No varying joint acts before it, so the axis is the same over the region."""
    var = set(b.varying)
    at = next((i for i, t in enumerate(b.chain.transforms) if t.joint in var), None)
    if at is None or b.chain.transforms[at].kind != "R":
        return None
    u = b.chain._forward_pass(np.asarray(q, float)[None], None).axes[at][0]
    if abs(u[0]) <= 1e-12 and abs(u[1]) <= 1e-12:  # z up to the rounding of a base's π
        u = np.array([0.0, 0.0, np.sign(u[2])])
    W, rows = b.weights, tuple(b.rows)
    if rows == (0, 1, 2):
        K = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
        ok = np.array_equal(W @ K, K @ W)  # W turns with the joint: ‖W Rᵀe‖ = ‖W e‖
    else:
        ok = rows == (0, 1) and u[0] == 0 and u[1] == 0 and W[0, 0] == W[1, 1] and (
            W[0, 1] == -W[1, 0])  # fmt: skip
    return (at, u) if ok else None


def _turned(A: NDArray, b: ChainBounds, turn: tuple[int, NDArray], dq: NDArray) -> NDArray:
    """``R(u, v)ᵀ A`` ``(k, n, l)``, with ``v`` the first varying joint's turn ``dq`` from its
    sub-box's centre: the same norms (:func:`_turning`), and the columns of every variable
    after that joint no longer depend on it (those before it still are affine in its cosine
    and sine: a rigid turn of the error), so its trapezoid's slack (eq. 3) reaches only
    those."""
    at, u = turn
    v = b.chain.transforms[at].joint_value(dq)
    cs, sn = np.cos(v)[:, None, None], np.sin(v)[:, None, None]
    if A.shape[1] == 2:  # the x, y rows of a turn about ±z
        sn = sn * np.sign(u[2])
        return np.stack([cs[:, 0] * A[:, 0] + sn[:, 0] * A[:, 1],
                         cs[:, 0] * A[:, 1] - sn[:, 0] * A[:, 0]], axis=1)  # fmt: skip
    ux = np.cross(u, A, axisb=1, axisc=1)
    ud = np.einsum("i,kil->kl", u, A)[:, None, :]
    return cs * A - sn * ux + (1 - cs) * u[None, :, None] * ud


def _slack_split(T: NDArray, r: NDArray, rev: NDArray[np.bool_], w: NDArray,
                 fallback: NDArray, joints: tuple) -> NDArray:  # fmt: skip
    """Per sub-box, the varying joint whose polygon of ``k`` sides adds most above its arc:
    from the samples ``T`` along each joint through the centre, ``f = a + b cos τ + c sin τ``,
    and a corner is the arc's point scaled by ``1/cos h``, ``h = r/k``:
    ``(b cos h ± c sin h) (1/cos h − 1)`` above it (its weighted column norms).  A prismatic
    joint adds nothing (its segment's ends are exact).  ``joints``: the varying joints and
    their sides; ``fallback`` where no joint adds anything."""
    m, d = r.shape
    if not d:
        return fallback
    var, sides = joints
    score = np.zeros((m, d))
    for a in np.flatnonzero(rev):
        line = [slice(None)] + [1 if rev[e] else 0 for e in range(d)]
        f0 = T[tuple(line)]
        line[a + 1] = 0
        fm = T[tuple(line)]
        line[a + 1] = 2
        fp = T[tuple(line)]
        ra = r[:, a]
        safe = np.where(ra > _TINY, ra, 1.0)[:, None, None]  # below: ~1e-13 of it, nothing
        bc = (fp + fm - 2 * f0) / (2 * (np.cos(safe) - 1))
        sc = (fp - fm) / (2 * np.sin(safe))
        h = safe / sides[a]
        for sign in (1.0, -1.0):
            X = (bc * np.cos(h) + sign * sc * np.sin(h)) * (1 / np.cos(h) - 1)
            score[:, a] = np.maximum(score[:, a], np.linalg.norm(X, axis=1) @ w)
        score[ra <= _TINY, a] = 0.0
    best = np.argmax(score, axis=1)
    return np.where(score[np.arange(m), best] > 0, np.asarray(var)[best], fallback)


def _steadiest(T: NDArray) -> int:
    """The joint along which the batch's Jacobians ``T`` ``(m, 3|2 …, n, l)`` change least
    from one end of the sub-boxes to the other (0 without a joint)."""
    ends = [np.abs(np.take(T, -1, axis=a + 1) - np.take(T, 0, axis=a + 1)).sum()
            for a in range(T.ndim - 3)]  # fmt: skip
    return int(np.argmin(ends)) if ends else 0


def _grouped(V: NDArray, a: int) -> NDArray:
    """The corner products ``V`` ``(m, c_1 … c_d, n, l)`` as groups ``(·, c_a, n, l)``: the
    products that differ in joint ``a``'s corner only."""
    if V.ndim == 3:
        return V.reshape(-1, 1, *V.shape[-2:])
    return np.moveaxis(V, a + 1, -3).reshape(-1, V.shape[a + 1], *V.shape[-2:])


def _largest(M: NDArray, w: NDArray, enough: float | None, boxes: int = 1) -> NDArray:
    """``max_s ‖M (s∘w)‖`` of every corner product, ``M`` ``(groups, g, n, l)`` (a group's
    products differ in one joint's corner; the ``boxes`` sub-boxes' groups in turn), exact,
    or an upper bound of it where that is within ``enough``: the product's radius, or the
    exact maximum of its group's mean ``A`` plus the radius of ``M − A`` (``‖M s‖ ≤ ‖A s‖ +
    ‖(M − A) s‖``: one corner search for the group, tight where the joint changes the
    Jacobian little); or, where the exact value of another product of its sub-box is already
    above that bound, the bound (:func:`_searched`): each sub-box's largest value is exact."""
    shape = M.shape[:2]
    if enough is None:
        return worst_corners(M.reshape(-1, *M.shape[2:]), w)[0].reshape(shape)
    U = np.empty(shape)
    step = max(1, _SLICE // int(np.prod(M.shape[1:])))
    for i in range(0, shape[0], step):  # slices that stay in the cache
        U[i : i + step] = _cheap(M[i : i + step], w, enough)
    search = U > enough
    if search.any():
        U = _searched(M.reshape(-1, *M.shape[2:]), w, U.reshape(boxes, -1),
                      search.reshape(boxes, -1)).reshape(shape)  # fmt: skip
    return U


def _cheap(M: NDArray, w: NDArray, enough: float) -> NDArray:
    """:func:`_largest`'s bounds without a search of the products themselves: each
    product's radius, lowered to its group's where that is above ``enough``."""
    U = zonotope_radius(M, w)
    some = np.any(U > enough, axis=1)
    if some.any() and M.shape[1] > 1:
        A = M[some].mean(axis=1)
        near = worst_corners(A, w)[0][:, None] + zonotope_radius(M[some] - A[:, None], w)
        U[some] = np.minimum(U[some], near)
    return U


def _searched(M: NDArray, w: NDArray, U: NDArray, search: NDArray) -> NDArray:
    """``U`` ``(boxes, p)`` with the exact worst of the products ``search`` selects, each
    sub-box's in decreasing ``U``, in windows of 1, 4, 16 … of them: a product whose ``U``
    is below its sub-box's largest exact value so far (by more than the rounding of ``U``)
    cannot raise the sub-box's maximum (its value is at most ``U``) and keeps ``U``.  A
    sub-box within ``enough`` has every selected product searched, as before; one above it,
    only those that could be its largest: its maximum is the same, at a fraction of the
    searches."""
    boxes, p = U.shape
    order = np.argsort(np.where(search, -U, np.inf), axis=1, kind="stable")
    best = np.full(boxes, -np.inf)
    out = U.copy()
    start, size = 0, 1
    while start < p:
        cols = order[:, start : start + size]
        cand = np.take_along_axis(U, cols, axis=1)
        # within rounding of the best (U is an upper bound only to its last bits): searched
        take = np.take_along_axis(search, cols, axis=1) & (cand > best[:, None] * (1 - 1e-12))
        if not take.any():  # sorted: no later product of any sub-box can be taken
            break
        bi, ci = np.nonzero(take)
        idx = cols[bi, ci]
        out[bi, idx] = worst_corners(M[bi * p + idx], w)[0]
        np.maximum.at(best, bi, out[bi, idx])
        start, size = start + size, size * 4
    return out


def evaluate_chain_boxes(b: ChainBounds, lo: NDArray, hi: NDArray,
                         enough: float | None = None) -> BoxBatch:  # fmt: skip
    """:func:`~mechtol.certification.bounds.evaluate_boxes` with each bound lowered to eq. 4's
    where that is tighter; with ``enough``, only the sub-boxes whose eq. 2 bound exceeds it
    are enclosed again, and none beyond what brings it within ``enough``."""
    batch = evaluate_boxes(b, lo, hi)
    again = np.ones(len(lo), bool) if enough is None else batch.upper > enough
    if not again.any():
        return batch
    raw = None if enough is None else (enough - b.margin) / (1 + ROUNDING) - b.remainder
    upper, split = batch.upper.copy(), batch.split.copy()
    arc, split[again] = _arc_bounds(b, lo[again], hi[again], raw, split[again])
    upper[again] = np.minimum(upper[again], arc)
    return replace(batch, upper=upper, split=split)
