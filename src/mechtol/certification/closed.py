"""Rigorous enclosures of a closed-loop mechanism's worst error over a box of its actuated
coordinates, and the check that the region is in one assembly mode (``certify`` on a
:class:`~mechtol.LoopMechanism`).

With the dimensions ``y`` in the tolerance box ``T = y₀ ± Δ`` and a sub-box ``Q = c ± r`` of
the actuated coordinates, every quantity below is enclosed by ball arithmetic over the box
(:mod:`mechtol.certification.balls`, the closure ``g(X, q, y)`` and its partials):

1. ``x̃``: Newton at ``(c, y₀)`` from the parent sub-box's solution (continuation).
2. Krawczyk (eq. 3): with ``Y = ∂g/∂X(x̃, c, y₀)⁻¹`` and ``[X] = x̃ ± ρ``,

       K = x̃ − Y g(x̃, Q, T) + (I − Y ∂g/∂X([X], Q, T)) ([X] − x̃) ⊆ int [X]

   proves that for every ``(q, y)`` in ``Q × T`` the loop closes at exactly one ``X`` in
   ``[X]``, that it lies in ``K``, and that no ``∂g/∂X`` there is singular (no Type 2
   singularity in the sub-box).  ``ρ`` starts from the first-order motion of ``X`` and is
   inflated at most :data:`_TRIES` − 1 times.
3. The error ``e(q, δ) = X(q, y₀ + δ) − X(q, y₀) = M δ``, ``M`` the mean of
   ``∂X/∂y = −A⁻¹ ∂g/∂y`` along the segment, with ``A = ∂g/∂X`` and ``G = ∂g/∂y`` enclosed
   over ``K × Q × T`` as ``A_m ± A_r``, ``G_m ± G_r`` and ``C = A_m⁻¹``; with ``E = |C| A_r``
   (plus ``|I − C A_m|``) and ``‖E‖∞ < 1`` (eq. 4):

       M ∈ −C G_m ± (|C| G_r + E𝟙 · ‖|C| (|G_m| + G_r)‖∞ / (1 − ‖E‖∞))

   and ``‖W e‖ ≤ max_s ‖W M_m (s∘Δ)‖ + ‖ |W| M_r Δ ‖`` (the first term by the exact corner
   search): the full model, for every point of the tolerance box.
4. One assembly mode: a sub-box's branch is the root's when its ``[X]`` contains the
   certified solution at its parent's centre (a point of its boundary), a tiny Krawczyk
   box around the parent's ``x̃``; a sub-box whose Krawczyk test fails passes its own
   centre's solution on to its halves with the ones it received, and the halves (or, when
   they fail too, their descendants) must contain each of them that lies in their box.
   Two solution branches on boxes with a common face, with ``∂g/∂X`` regular on both, that
   agree at one point of it agree on the whole face (the set where they agree is closed,
   and open by the implicit-function theorem), so they join into one continuous branch.
   By induction over the tree, gluing the two halves of every bisection at the parent's
   centre, all the leaves under a sub-box form one branch through every solution it
   received: every leaf is on the branch through the root's ``x̃``, whatever the number of
   assembly modes.  A chain of :data:`SLOTS` failed tests, or a centre where Newton or the
   point test fails, stops the certification with the pose: a Type 2 singularity, or a
   pose where the loop does not close, in the region (or a tolerance box too large to
   enclose there, reported as such).

The gap between the bound and the true maximum is first order in the sub-box's size; closed
loops have few actuated coordinates, so bisection still converges in seconds.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError
from ..kinematics.closedloop import LoopMechanism
from .balls import Ball
from .bounds import _INFLATE, ROUNDING, BoxBatch, _vertices, worst_corners
from .grouped import closure_groups, grouped_worst
from .region import Region

__all__ = ["SLOTS", "LoopBounds", "absolute", "corner_errors", "evaluate_loop_boxes",
           "loop_error"]  # fmt: skip

SLOTS = 20  # consecutive failed Krawczyk tests (bisections) before the region is refused
_VERTEX_DIMS = 4  # sample the vertices up to this many varying coordinates (2^d each)
_REFINE = 2  # Taylor forms of the sensitivity per sub-box (see _sensitivity)
_SECOND_E = 0.4  # the second-order form only where ‖|I − C A|‖∞ is below this
_SECOND = 4  # passes of the second-order form of ∂M/∂q per sub-box (see _second_order)
_TRIES = 6  # Krawczyk tests per sub-box, ρ inflated to 1.5 × the reach between them


@dataclass(frozen=True, eq=False)
class LoopBounds:
    """What a batch of a loop's sub-boxes needs, built once per certification (picklable
    when the closure is a module-level function).

    Attributes
    ----------
    mechanism : LoopMechanism
        The loop (closure, partials, Newton's method).
    names : tuple of str
        The toleranced dimensions (all of ``y``).
    tolerances : ndarray, shape (ny,)
        Δ (SI).
    weights : ndarray, shape (n, nX)
        ``W P`` of ``‖W δf‖ ≤ C`` on ``δX`` (``P``: the mechanism's rows of ``X``).
    nominal : ndarray, shape (ny,)
        ``y₀``.
    varying : tuple of int
        Actuated coordinates that vary over the region.
    root : ndarray, shape (nX,)
        The solution at the region's centre: the assembly mode certified.
    center : ndarray, shape (nq,)
        The region's centre.
    widths : ndarray, shape (nq,)
        The region's half-widths (which coordinate a sub-box is widest in, relatively).
    target : float
        The requirement ``C``: the costlier vertex bound is computed only for the sub-boxes
        the first bound leaves above it.
    groups : tuple of ndarray or None
        The tolerances by the one closure row each enters (:func:`closure_groups`): the
        corner searches over their few directions.  None: every column its own.
    """

    mechanism: LoopMechanism
    names: tuple[str, ...]
    tolerances: NDArray[np.float64]
    weights: NDArray[np.float64]
    nominal: NDArray[np.float64]
    varying: tuple[int, ...]
    root: NDArray[np.float64]
    center: NDArray[np.float64]
    widths: NDArray[np.float64] | None = None
    target: float = np.inf
    groups: tuple[NDArray[np.int_], ...] | None = None

    @classmethod
    def build(cls, mech: LoopMechanism, tolerances, region: Region, weights=None,
              target: float = np.inf) -> LoopBounds:  # fmt: skip
        """The bounds of ``mech`` over ``region``; the assembly mode is the one the
        mechanism's guess at its pose nearest the region's centre selects."""
        n = len(mech.outputs)
        W = np.eye(n) if weights is None else np.asarray(weights, dtype=float)
        W = np.diag(W) if W.ndim == 1 else W
        if W.shape[1] != n:
            raise InputError(f"weights are {W.shape} for {n} outputs of {mech.name}")
        W = W @ mech.selection  # on X: the outputs are its rows
        y0 = np.array([v.nominal for v in mech.variables])
        c = region.center
        near = int(np.argmin(np.linalg.norm(mech.poses.values - c, axis=1)))
        x, ok = mech.solve(c[None], y0, mech.assembly[near][None])
        if not ok[0]:
            raise InputError(f"{mech.name}: the loop does not close at the region's centre "
                             f"q = {_fmt(c)}")  # fmt: skip
        b = cls(mech, tuple(v.name for v in mech.variables), np.asarray(tolerances, float),
                W, y0, region.varying, x[0], c, (region.hi - region.lo) / 2,
                float(target))  # fmt: skip
        _screen(b, region)
        nX, nq = len(b.root), len(c)
        ga = _closure(b, b.root[None], np.zeros((1, nX)), c[None], np.zeros((1, nq)),
                      b.tolerances, deriv=True)  # fmt: skip
        G = ga.dm[0, :, nX + nq :]
        groups = closure_groups(G, -W @ np.linalg.solve(ga.dm[0, :, :nX], G))
        return replace(b, groups=groups)

    @property
    def width(self) -> int:
        """Floats of state per sub-box: the guess, the slot count and :data:`SLOTS` slots of
        (point, solution box)."""
        nX, nq = len(self.root), self.mechanism.poses.values.shape[1]
        return nX + 1 + SLOTS * (nq + 2 * nX)

    def root_state(self) -> NDArray:
        """The state of the region's box: the root solution as guess, no slot."""
        s = np.full(self.width, np.nan)
        s[: len(self.root)] = self.root
        s[len(self.root)] = 0
        return s[None]


def absolute(mech: LoopMechanism, tolerances) -> NDArray:
    """The half-widths in SI: a relative variable's tolerance (δv/v) times ``|v|``."""
    y0 = np.array([v.nominal for v in mech.variables])
    rel = np.array([v.variation == "relative" for v in mech.variables], dtype=bool)
    return np.asarray(tolerances, dtype=float) * np.where(rel, np.abs(y0), 1.0)


def _screen(b: LoopBounds, region: Region, per_axis: int = 17) -> None:
    """Refuse at once what the branch and bound would refuse late: a grid of the region
    (``per_axis`` points on each varying coordinate, 1024 at most) followed from the centre;
    the loop must close at every point and ``det ∂g/∂X`` keep its sign (a change means a Type 2
    singularity, or a change of assembly mode, between two points)."""
    var = list(b.varying)
    n = max(2, min(per_axis, int(1024 ** (1 / max(len(var), 1)))))
    axes = [np.linspace(region.lo[i], region.hi[i], n) for i in var]
    Q = np.tile(region.center, (n ** len(var), 1))
    if var:
        Q[:, var] = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(var))
    X, ok = _follow(b, np.tile(b.center, (len(Q), 1)), np.tile(b.root, (len(Q), 1)), Q, 16)
    if not ok.all():
        _refuse(b, Q[np.flatnonzero(~ok)[0]], "the loop does not close (no assembly there)")
    det = np.linalg.det(b.mechanism._g_X(X, Q, b.nominal))
    sign = np.sign(np.linalg.det(b.mechanism._g_X(b.root[None], b.center[None], b.nominal)))
    flip = np.flatnonzero(np.sign(det) != sign)
    if flip.size:
        _refuse(b, Q[flip[0]], "det ∂g/∂X has the opposite sign to the region's centre's: "
                               "a Type 2 singularity (or another assembly mode) lies "
                               "between")  # fmt: skip
    enclosed = _enclosable(b, X, Q)  # at once, not after the budget
    if not enclosed.all():
        raise _too_large(b, Q[np.flatnonzero(~enclosed)[0]])


def _fmt(q) -> str:
    return "[" + ", ".join(f"{v:.6g}" for v in np.asarray(q).ravel()) + "]"


def _closure(b: LoopBounds, Xm, Xr, qm, qr, yr, deriv: bool) -> Ball:
    """``g`` over ``(Xm ± Xr, qm ± qr, y₀ ± yr)``; with ``deriv`` its partials too, columns
    ``[X | q | y]`` (forward mode in all of them)."""
    nX, nq, ny = Xm.shape[1], qm.shape[1], len(b.nominal)
    if deriv:
        n = nX + nq + ny
        X, q = Ball.seeded(Xm, Xr, 0, n), Ball.seeded(qm, qr, nX, n)
        y = Ball.seeded(b.nominal, yr, nX + nq, n)
    else:
        X, q, y = Ball(Xm, Xr), Ball(qm, qr), Ball(b.nominal, np.broadcast_to(yr, (ny,)))
    return _checked(b, b.mechanism.closure(X, q, y), Xm.shape)


def _checked(b: LoopBounds, g, shape) -> Ball:
    if not isinstance(g, Ball) or g.shape != shape:
        raise InputError(f"{b.mechanism.name}: the closure returned {type(g).__name__} of "
                         f"shape {getattr(g, 'shape', None)} on enclosures; it must be written "
                         "with numpy array operations on its arguments")  # fmt: skip
    return g


def _krawczyk(b: LoopBounds, x, Y, c, r, yr, rho) -> tuple:
    """Eq. 3 with ε-inflation: ``(ok, ρ, K_mid, K_rad, partials)`` per sub-box, ``partials``
    the last test's enclosures of ``∂g/∂X`` and ``∂g/∂y`` over ``[X] = x̃ ± ρ`` (see
    :func:`_partials`): they hold over ``K ⊆ [X]`` too, where the test passed."""
    nX = x.shape[1]
    g = _closure(b, x, np.zeros_like(x), c, r, yr, deriv=False)
    g0 = _closure(b, x, np.zeros_like(x), c, np.zeros_like(c), 0.0, deriv=False)
    absY = np.abs(Y)
    ok = np.zeros(len(x), bool)
    for _ in range(_TRIES):
        ga = _closure(b, x, rho, c, r, yr, deriv=True)
        step, Yr = _preconditioned(Y, g, g0, ga, (nX, r, yr))
        Kmid = x + step
        parts = _partials(b, (x, rho), (c, r), yr, ga)
        Am, Ar, _, _, centred = parts
        IYA = np.abs(np.eye(nX) - Y @ Am) + absY @ Ar
        if centred is not None:  # |I − Y A| ≤ |I − Y A₀| + the wrapped variation
            YAm, YAr = _wrapped(Y, centred, slice(0, nX))
            IYA = np.minimum(IYA, np.abs(np.eye(nX) - YAm) + YAr)
        Krad = Yr[..., None] + IYA @ rho[..., None]
        Krad = Krad[..., 0] * (1 + 1e-12) + 1e-15 * np.abs(Kmid)
        reach = np.abs(Kmid - x) + Krad
        ok = np.all(reach < rho, axis=1) & np.all(np.isfinite(reach), axis=1)
        if ok.all():
            break
        rho = np.where(ok[:, None], rho, 1.5 * np.where(np.isfinite(reach), reach, rho))
    return ok, rho, Kmid, Krad, parts


def _preconditioned(Y, g: Ball, g0: Ball, ga: Ball, sizes) -> tuple[NDArray, NDArray]:
    """``x̃ − Y g(x̃, Q, T)`` enclosed as ``mid ± rad``: the intersection of the natural
    enclosure ``Y (g_m ± g_r)`` with the preconditioned mean-value form
    ``Y g(x̃, c, y₀) + (Y ∂g/∂(q, y)) (Q − c, T − y₀)``, the partials those of ``ga`` (over
    ``[X] ∋ x̃``).  The natural one's overestimate does not shrink with the sub-box when the
    closure's terms cancel (a hexapod's ``‖v‖² − ℓ(q)²``); the mean-value one's does, and
    ``Y ∂g/∂q ≈ −∂X/∂q`` keeps it at the solution's own motion (no wrapping by ``|Y|``)."""
    nX, r, yr = sizes
    nq, absY = r.shape[1], np.abs(Y)
    x_nat = -np.einsum("mij,mj->mi", Y, g.m)
    r_nat = (absY @ g.r[..., None])[..., 0]
    D = ga.dm[..., nX:]
    w = np.concatenate([r, np.broadcast_to(yr, (len(r), D.shape[-1] - nq))], axis=1)
    spread = np.einsum("mij,mj->mi", np.abs(Y @ D), w)
    spread += np.einsum("mij,mj->mi", absY @ ga.dr[..., nX:], w)
    x_mv = -np.einsum("mij,mj->mi", Y, g0.m)
    r_mv = (absY @ g0.r[..., None])[..., 0] + spread * (1 + 1e-12)
    r_mv += nX * 2.0**-52 * np.einsum("mij,mj->mi", np.abs(Y) @ np.abs(D), w)  # Y D rounding
    return _meet((x_nat, r_nat), (x_mv, r_mv))


def _meet(a: tuple[NDArray, NDArray], b: tuple[NDArray, NDArray]) -> tuple[NDArray, NDArray]:
    """The intersection of two enclosures ``mid ± rad`` of the same values, as ``mid ±
    rad``, widened by its rounding; where rounding leaves them disjoint, the first."""
    lo = np.maximum(a[0] - a[1], b[0] - b[1])
    hi = np.minimum(a[0] + a[1], b[0] + b[1])
    bad = ~(lo <= hi)  # NaN or disjoint: no reason to trust the second
    lo, hi = np.where(bad, a[0] - a[1], lo), np.where(bad, a[0] + a[1], hi)
    wide = ~(np.isfinite(lo) & np.isfinite(hi))  # unbounded: the first's midpoint, radius ∞
    lo, hi = np.where(wide, a[0], lo), np.where(wide, a[0], hi)
    mid = (lo + hi) / 2
    rad = (hi - lo) / 2 * (1 + 1e-12) + np.abs(mid) * 2.0**-52
    return mid, np.where(wide, np.inf, rad)


def _partials(b: LoopBounds, X, q, yr, ga: Ball) -> tuple:
    """``∂g/∂X`` and ``∂g/∂y`` over ``(X_m ± X_r, q_m ± q_r, y₀ ± y_r)`` as ``(A_m, A_r, G_m,
    G_r, centred)``: the natural enclosure ``ga`` and, when the mechanism gives its partials
    on enclosures (``closure_partials``), its intersection with their mean-value form
    ``P(X_m, q_m, T) + ∂P/∂(X, q)(box) · (X_r, q_r)``, second order in the sub-box's size
    where the natural one is first order (a hexapod's unit leg vectors over a box of poses).
    ``centred`` is that form's ``(P₀ mid, P₀ rad, ∂P mid, ∂P rad, (X_r, q_r))`` (None
    without ``closure_partials``): a preconditioner applied to it before taking absolute
    values keeps the partials' variation from being wrapped (:func:`_wrapped`)."""
    (Xm, Xr), (qm, qr) = X, q
    nX, nq = Xm.shape[1], qm.shape[1]
    nat = (np.concatenate([ga.dm[..., :nX], ga.dm[..., nX + nq :]], axis=-1),
           np.concatenate([ga.dr[..., :nX], ga.dr[..., nX + nq :]], axis=-1))  # fmt: skip
    f, centred = b.mechanism.closure_partials, None
    if f is not None:
        y = Ball(b.nominal, np.broadcast_to(yr, b.nominal.shape))
        P0 = f(Ball(Xm, np.zeros_like(Xm)), Ball(qm, np.zeros_like(qm)), y)
        n = nX + nq
        Pd = f(Ball.seeded(Xm, Xr, 0, n), Ball.seeded(qm, qr, nX, n), y)
        if not isinstance(P0, Ball) or P0.shape != nat[0].shape:
            raise InputError(f"{b.mechanism.name}: closure_partials returned shape "
                             f"{getattr(P0, 'shape', None)} on enclosures, not "
                             f"{nat[0].shape}")  # fmt: skip
        w = np.concatenate([Xr, qr], axis=1)
        P0r = P0.r + 2.0**-50 * np.abs(P0.m)
        spread = np.einsum("mijk,mk->mij", np.abs(Pd.dm) + Pd.dr, w) * (1 + 1e-12)
        nat = _meet(nat, (P0.m, P0r + spread))
        centred = (P0.m, P0r, Pd.dm, Pd.dr, w)
    m, r = nat
    return m[..., :nX], r[..., :nX], m[..., nX:], r[..., nX:], centred


def _wrapped(Y: NDArray, part: tuple, cols: slice) -> tuple[NDArray, NDArray]:
    """``Y P`` over the sub-box for the columns ``cols`` of the centred partials ``part``:
    ``(Y P₀, |Y| P₀_r + Σ_k (|Y ∂_k P_m| + |Y| ∂_k P_r) w_k)`` (mid, rad): the preconditioned
    mean-value form, with the rounding of the products."""
    P0m, P0r, Dm, Dr, w = part
    P0m, P0r, Dm, Dr = P0m[..., cols], P0r[..., cols], Dm[..., cols, :], Dr[..., cols, :]
    absY = np.abs(Y)
    YD = np.einsum("mij,mjlk->milk", Y, Dm)
    n = Y.shape[-1]
    rad = absY @ P0r + np.einsum("milk,mk->mil", np.abs(YD), w)
    rad += absY @ np.einsum("mjlk,mk->mjl", Dr, w)
    rad += n * 2.0**-52 * (absY @ (np.abs(P0m) + np.einsum("mjlk,mk->mjl", np.abs(Dm), w)))
    return Y @ P0m, rad * (1 + 1e-12)


def _sensitivity(b: LoopBounds, Kmid, Krad, c, r, parts=None) -> tuple:
    """Eq. 4: ``(ok, M_m, M_r, taylor, inv)`` over ``K × Q × T``; with the mechanism's partials on
    enclosures, intersected with the Taylor form ``M(K_m, c, T) + Σ_k ∂M/∂z_k · w_k`` over
    ``z = (X, q)`` (:func:`_taylor`), whose gap is the sensitivity's own variation over the
    sub-box rather than the enclosures' overestimate of it.  ``∂M/∂z`` is enclosed through
    ``M`` over the sub-box, so the Taylor form is taken :data:`_REFINE` times, each from the
    tighter ``M`` the last one gave (every step a valid enclosure: intersections of them).
    ``parts``: the partials over a box of ``X`` containing ``K`` (the Krawczyk test's, over
    ``T``), else enclosed over ``K`` here."""
    nX = Kmid.shape[1]
    if parts is None:
        ga = _closure(b, Kmid, Krad, c, r, b.tolerances, deriv=True)
        parts = _partials(b, (Kmid, Krad), (c, r), b.tolerances, ga)
    Am, Ar, Gm, Gr, centred = parts
    ok, Mm, Mr, inv = _solved(Am, Ar, Gm, Gr, centred)
    if centred is None or not ok.any():
        return ok, Mm, Mr, None, inv
    for _ in range(_REFINE):
        taylor = _taylor(centred, (Mm, Mr), inv, nX)
        Tm = taylor[0]
        Tr = taylor[1] + np.einsum("milk,mk->mil", np.abs(taylor[2]) + taylor[3], taylor[4])
        good = (ok & np.all(np.isfinite(Tr), axis=(1, 2)))[:, None, None]
        mid, rad = _meet((Mm, Mr), (Tm, np.where(good, Tr, np.inf)))
        Mm, Mr = np.where(good, mid, Mm), np.where(good, rad, Mr)
    return ok, Mm, Mr, taylor, inv


def _solved(Am, Ar, Gm, Gr, centred) -> tuple:
    """``M = −A⁻¹ G`` enclosed (eq. 4) for ``A ∈ A_m ± A_r``, ``G ∈ G_m ± G_r``:
    ``(ok, M_m, M_r, (C, E, ‖E‖∞))``; with ``centred`` partials, ``|I − C A|`` and
    ``|C (G − G_m)|`` from them preconditioned by ``C`` before absolute values."""
    nX = Am.shape[-1]
    Cinv = _inverse(Am)
    absC = np.abs(Cinv)
    E = absC @ Ar + np.abs(np.eye(nX) - Cinv @ Am)
    CGr = absC @ Gr  # |C (G − G_m)| over the box
    if centred is not None:  # the same preconditioned by C before absolute values
        CAm, CAr = _wrapped(Cinv, centred, slice(0, nX))
        E = np.minimum(E, np.abs(np.eye(nX) - CAm) + CAr)
        CGm, CGrc = _wrapped(Cinv, centred, slice(nX, None))
        CGr = np.minimum(CGr, CGrc + np.abs(CGm - Cinv @ Gm))
    e = E.sum(axis=2).max(axis=1)  # ‖E‖∞
    Mm = -Cinv @ Gm
    V = absC @ (np.abs(Gm) + Gr)  # |C|(|G_m| + G_r)
    size = np.max(V, axis=1)  # its ‖·‖∞ per column
    with np.errstate(divide="ignore", invalid="ignore"):
        spill = E.sum(axis=2)[:, :, None] * (size / (1 - e)[:, None])[:, None, :]
    spill = np.minimum(spill, _neumann(E, e, V))
    Mr = CGr + spill
    Mr = Mr * (1 + 1e-12) + 4 * nX * 2.0**-52 * (absC @ np.abs(Gm))
    ok = (e < 1) & np.all(np.isfinite(Mr), axis=(1, 2))
    return ok, Mm, Mr, (Cinv, E, e)


def _taylor(centred: tuple, M: tuple, inv: tuple, nX: int) -> tuple:
    """``M`` over the sub-box as ``M(K_m, c, T) + Σ_k ∂M/∂z_k(box) w_k``: the mean value
    theorem in ``z = (X, q)`` for each ``y`` of ``T``, with ``∂M/∂z_k = −A⁻¹ (∂A/∂z_k M +
    ∂G/∂z_k)``, ``M`` the box's enclosure and ``A⁻¹ B ∈ C B_m ± (|C| B_r + E𝟙 ‖|C|(|B_m| +
    B_r)‖∞ / (1 − ‖E‖∞))`` as in eq. 4.  Returns ``(M₀ mid, M₀ rad, ∂M mid, ∂M rad, w)``
    (``∂M`` per ``z_k``: (m, nX, ny, n)); ``M₀ rad`` ∞ where the centre's own enclosure
    fails."""
    P0m, P0r, Dm, Dr, w = centred
    Mm, Mr = M
    Cinv, E, e = inv
    ok0, M0m, M0r, _ = _solved(P0m[..., :nX], P0r[..., :nX], P0m[..., nX:], P0r[..., nX:], None)
    DAm, DAr, DGm, DGr = Dm[..., :nX, :], Dr[..., :nX, :], Dm[..., nX:, :], Dr[..., nX:, :]
    Bm = np.einsum("mijk,mjl->milk", DAm, Mm) + DGm
    Br = (np.einsum("mijk,mjl->milk", np.abs(DAm), Mr)
          + np.einsum("mijk,mjl->milk", DAr, np.abs(Mm) + Mr) + DGr)  # fmt: skip
    absC = np.abs(Cinv)
    CB = np.einsum("mij,mjlk->milk", Cinv, Bm)
    CBr = np.einsum("mij,mjlk->milk", absC, Br)
    V = np.einsum("mij,mjlk->milk", absC, np.abs(Bm) + Br)
    size = np.max(V, axis=1)  # (m, ny, n)
    with np.errstate(divide="ignore", invalid="ignore"):
        spill = E.sum(axis=2)[:, :, None, None] * (size / (1 - e)[:, None, None])[:, None]
    spill = np.minimum(spill, _neumann(E, e, V))
    Dr = (CBr + spill) * (1 + 1e-10)
    Dr += 8 * nX * 2.0**-52 * np.einsum("mij,mjlk->milk", absC, np.abs(Bm) + Br)
    return M0m, np.where(ok0[:, None, None], M0r, np.inf), -CB, Dr, w


_TERMS = 8  # of the Neumann series in :func:`_neumann`, the rest bounded by its tail
_POWER_STEPS = 12  # towards E's Perron vector, for the tail's weights (:func:`_weighted_tail`)


def _neumann(E: NDArray, e: NDArray, V: NDArray) -> NDArray:
    """``|(A⁻¹ − C) B| = |Σ_{k≥1} Zᵏ C B| ≤ Σ_{k≥1} Eᵏ V`` for ``Z = I − CA``, ``|Z| ≤ E``,
    ``V = |C|(|B_m| + B_r)``: row by row, where eq. 4's ``E𝟙 ‖V‖∞ / (1 − ‖E‖∞)`` gives
    every row its column's largest entry (a hexapod's error rows, in m, took the rotation
    rows' size). :data:`_TERMS` powers of ``E`` summed (:func:`_series`) and applied in one
    product, then the tail, the smaller of ``eᵏ ‖V‖∞ / (1 − e)`` (``e = ‖E‖∞ < 1``) and its
    weighted form (:func:`_weighted_tail`), each step rounded up; ∞ where ``e ≥ 1``."""
    S, tail = _series(E, e)
    shape = (-1,) + (1,) * (V.ndim - 1)
    with np.errstate(invalid="ignore", over="ignore"):
        flat = tail.reshape(shape) * np.max(V, axis=1, keepdims=True)
        out = _left(S, V) * (1 + 1e-12) + np.minimum(flat, _weighted_tail(E, V))
    return np.where((e < 1).reshape(shape), out * (1 + 1e-12), np.inf)  # no series: no bound


def _weighted_tail(E: NDArray, V: NDArray) -> NDArray:
    """``Σ_{k>T} Eᵏ V ≤ λ^{T+1} / (1 − λ) · u · max_j (V_j / u_j)`` for any ``u > 0`` with
    ``E u ≤ λ u`` (then ``Eᵏ V ≤ λᵏ u max_j (V_j / u_j)``, ``E ≥ 0``), ``u`` from a few power
    steps on ``E``: ``λ`` near the spectral radius of ``E``, below ``‖E‖∞`` where rows of
    different sizes (a leg's joint motions and the tool's error) meet; ∞ where ``λ ≥ 1``."""
    m, n = E.shape[:2]
    u = np.ones((m, n))
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        for _ in range(_POWER_STEPS):
            u = np.einsum("mij,mj->mi", E, u)
            u = u / np.max(u, axis=1, keepdims=True) + 1e-3  # positive, near E's Perron vector
        u = np.where(np.isfinite(u), u, 1.0)
        lam = np.max(np.einsum("mij,mj->mi", E, u) * (1 + 1e-12) / u, axis=1)
        tail = np.where(lam < 1, lam ** (_TERMS + 1) / (1 - lam), np.inf) * (1 + 1e-12)
        shape = (m, n) + (1,) * (V.ndim - 2)
        scale = np.max(V / u.reshape(shape), axis=1, keepdims=True)
        return tail.reshape((m,) + (1,) * (V.ndim - 1)) * u.reshape(shape) * scale


def _series(E: NDArray, e: NDArray) -> tuple[NDArray, NDArray]:
    """``(Σ_{k=1}^{T} Eᵏ, e^{T+1}/(1 − e))`` (m, n, n), (m,) for ``T =`` :data:`_TERMS`, the
    products rounded up; the tail ∞ (or NaN) where ``e ≥ 1``."""
    term, S = E, E.copy()
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # e ≥ 1: no bound
        for _ in range(_TERMS - 1):
            term = (term @ E) * (1 + 1e-12)
            S += term
        tail = e ** (_TERMS + 1) / (1 - e)
    return S * (1 + 1e-12), tail


def _inverse(A: NDArray) -> NDArray:
    """``A⁻¹`` per row; NaN for singular rows."""
    out = np.full(A.shape, np.nan)
    ok = np.all(np.isfinite(A), axis=(1, 2))
    ok[ok] = np.abs(np.linalg.det(A[ok])) > 0
    out[ok] = np.linalg.inv(A[ok])
    return out


def _point(b: LoopBounds, X, q) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """At the points ``(X, q, y₀)``: ``Y = (∂g/∂X)⁻¹``, ``J = −Y ∂g/∂y``, ``J_q = −Y ∂g/∂q``
    and ``Y g`` (the Newton step)."""
    nX, nq = X.shape[1], q.shape[1]
    ga = _closure(b, X, np.zeros_like(X), q, np.zeros_like(q), 0.0, deriv=True)
    Y = _inverse(ga.dm[..., :nX])
    J = -Y @ ga.dm[..., nX + nq :]
    Jq = -Y @ ga.dm[..., nX : nX + nq]
    return Y, J, Jq, np.einsum("mij,mj->mi", Y, ga.m)


class _Slots(NamedTuple):
    """The solutions a sub-box's state carries: ``count`` used slots, each a point ``P``
    with its solution box ``[lo, hi]``."""

    count: NDArray
    P: NDArray
    lo: NDArray
    hi: NDArray


def _unpack(b: LoopBounds, state: NDArray) -> tuple[NDArray, _Slots]:
    nX, nq = len(b.root), b.mechanism.poses.values.shape[1]
    m, k = len(state), nX + 1
    P = state[:, k : k + SLOTS * nq].reshape(m, SLOTS, nq)
    k += SLOTS * nq
    lo = state[:, k : k + SLOTS * nX].reshape(m, SLOTS, nX)
    hi = state[:, k + SLOTS * nX :].reshape(m, SLOTS, nX)
    return state[:, :nX], _Slots(state[:, nX].astype(int), P, lo, hi)


def _pack(x, count, P, lo, hi) -> NDArray:
    m = len(x)
    return np.concatenate([x, count[:, None].astype(float), P.reshape(m, -1), lo.reshape(m, -1),
                           hi.reshape(m, -1)], axis=1)  # fmt: skip


def _consistent(lo, hi, X_lo, X_hi, slots: _Slots) -> NDArray[np.bool_]:
    """Every slot whose point lies in the sub-box has its solution box inside ``[X]``."""
    count, P, S_lo, S_hi = slots
    used = np.arange(SLOTS)[None] < count[:, None]
    inside = np.all((P >= lo[:, None]) & (P <= hi[:, None]), axis=2) & used
    held = np.all((S_lo >= X_lo[:, None]) & (S_hi <= X_hi[:, None]), axis=2)
    return np.all(~inside | held, axis=1)


def corner_errors(mech: LoopMechanism, d, Q, S, X0, weights=None, box=None) -> NDArray:
    """Full-model ``‖W (X(q, y₀ + s∘Δ) − X(q, y₀))‖`` (``W`` on ``X``; the mechanism's
    output rows by default) at ``Q[k]`` with corner ``S[k]``,
    Newton from the nominal solutions ``X0[k]``, one solve per distinct corner.  −inf where
    Newton does not converge, where the solution jumped by more than 1 % of the mechanism's
    size (another assembly mode), or outside ``box = (lo, hi)`` (k, nX) when given."""
    y0 = np.array([v.nominal for v in mech.variables])
    W = mech.selection if weights is None else weights
    jump = 1e-2 * max(1.0, float(np.abs(y0).max()))
    out = np.full(len(Q), -np.inf)
    corners, which = np.unique(S, axis=0, return_inverse=True)
    for i, s in enumerate(corners):
        rows = np.flatnonzero(which.ravel() == i)
        X1, ok = mech.solve(Q[rows], y0 + s * d, X0[rows])
        ok &= np.linalg.norm(X1 - X0[rows], axis=1) <= jump
        if box is not None:
            ok &= np.all((X1 >= box[0][rows]) & (X1 <= box[1][rows]), axis=1)
        out[rows] = np.where(ok, np.linalg.norm((X1 - X0[rows]) @ W.T, axis=1), -np.inf)
    return out


def _errors(b: LoopBounds, Q, S, X0, box=None) -> NDArray:
    return corner_errors(b.mechanism, b.tolerances, Q, S, X0, b.weights, box)


def _samples(b: LoopBounds, lo, hi, x, jacobians, good, K, taylor=None):
    """Full-model errors at the centre and the vertices (all of them up to 4 varying
    coordinates; beyond, the one where the affine model of the sensitivity, ``taylor``,
    puts the centre's worst corner highest), each at the worst corner of its own linear
    model, both signs, kept where the nominal and perturbed solutions lie in the sub-box's
    ``K`` (on the certified branch); ``jacobians``: the centres' ``(∂X/∂y, ∂X/∂q)``."""
    (Jc, Jq), m, var = jacobians, len(lo), list(b.varying)
    c = (lo + hi) / 2
    _, Sc = worst_corners(np.einsum("ij,mjl->mil", b.weights, Jc), b.tolerances)  # centres'
    V = _sample_vertices(b, Sc, taylor, m)
    nv = V.shape[1]
    Qv = np.repeat(c[:, None], nv, axis=1)
    Qv[:, :, var] += V * ((hi - lo) / 2)[:, var][:, None]
    Qv = np.clip(Qv, lo[:, None], hi[:, None])
    guess = x[:, None] + np.einsum("mij,mvj->mvi", Jq, Qv - c[:, None])
    nX, nq = x.shape[1], c.shape[1]
    Xv, okv = b.mechanism.solve(Qv.reshape(-1, nq), b.nominal, guess.reshape(-1, nX))
    Jv = _point(b, Xv, Qv.reshape(-1, nq))[1]
    Q = np.concatenate([c[:, None], Qv], axis=1).reshape(-1, nq)
    X0 = np.concatenate([x[:, None], Xv.reshape(m, nv, nX)], axis=1).reshape(len(Q), nX)
    _, Sv = worst_corners(np.einsum("ij,kjl->kil", b.weights, Jv), b.tolerances)
    S = np.concatenate([Sc[:, None], Sv.reshape(m, nv, Sc.shape[1])], axis=1).reshape(len(Q), -1)
    box = np.repeat(np.arange(m), 1 + nv)
    K = (K[0][box], K[1][box])
    plus, minus = _errors(b, Q, S, X0, K), _errors(b, Q, -S, X0, K)
    solved = np.concatenate([np.ones((m, 1), bool), okv.reshape(m, nv)], axis=1).ravel()
    on = np.all((X0 >= K[0]) & (X0 <= K[1]), axis=1) & good[box] & solved
    e = np.where(on, np.maximum(plus, minus), -np.inf).reshape(m, -1)
    idx = np.arange(m) * e.shape[1] + np.argmax(e, axis=1)
    sign = np.where(plus[idx] >= minus[idx], 1, -1)
    return np.maximum(e.max(axis=1), 0.0), Q[idx], (S[idx] * sign[:, None]).astype(np.int8)


def _sample_vertices(b: LoopBounds, S, taylor, m: int) -> NDArray:
    """The vertices ``(m, v, d)`` (in ±1 of the half-widths) where :func:`_samples` looks;
    ``S`` the centres' worst corners."""
    d = len(b.varying)
    if d <= _VERTEX_DIMS or taylor is None:
        V = _vertices(d) if d <= _VERTEX_DIMS else np.zeros((0, d))
        return np.broadcast_to(V, (m, *V.shape))
    M0m, _, Dm, _, w = taylor
    nX = M0m.shape[1]
    cols = [nX + j for j in b.varying]
    e0 = np.einsum("ij,mjl,ml->mi", b.weights, M0m, S * b.tolerances)
    de = np.einsum("ij,mjlk,ml->mik", b.weights, Dm[..., cols], S * b.tolerances) * w[:, None, cols]
    V = _vertices(d)
    E = e0[:, None] + np.einsum("mik,vk->mvi", np.nan_to_num(de), V)
    return V[np.argmax(np.einsum("mvi,mvi->mv", E, E), axis=1)][:, None]


def evaluate_loop_boxes(
    b: LoopBounds, lo: NDArray, hi: NDArray, state: NDArray, retry: bool = True,
    enough: float | None = None,
) -> BoxBatch:
    """Eqs. 3–4, the assembly-mode check and the full-model samples on the sub-boxes
    ``[lo, hi]`` ``(m, nq)`` with their states (see :attr:`LoopBounds.width`).  A sub-box
    whose Newton solution left the assembly mode is evaluated again from its parent's
    solution followed to its centre in small steps."""
    m, var, nX = len(lo), list(b.varying), len(b.root)
    c, r = (lo + hi) / 2, (hi - lo) / 2 * (1 + _INFLATE)
    slots = _unpack(b, state)[1]
    x = _centres(b, c, state, careful=not retry)
    Y, Jc, Jq, step = _point(b, x, c)
    if not np.all(np.isfinite(Y)):
        _refuse(b, c[np.flatnonzero(~np.all(np.isfinite(Y), axis=(1, 2)))[0]],
                "∂g/∂X is singular (a Type 2 singularity)")  # fmt: skip
    scale = max(1.0, float(np.abs(b.nominal).max()))
    tiny = 4 * np.abs(step) + 1e-13 * scale
    pok, _prho, pmid, prad, _ = _krawczyk(b, x, Y, c, np.zeros_like(c), 0.0, tiny)
    if not pok.all():
        _refuse(b, c[np.flatnonzero(~pok)[0]], "the solution is not isolated (a Type 2 "
                                               "singularity)")  # fmt: skip
    rho0 = 1.5 * (np.abs(Jq) @ r[..., None] + np.abs(Jc) @ b.tolerances[:, None])[..., 0]
    ok, rho, Kmid, Krad, parts = _krawczyk(b, x, Y, c, r, b.tolerances, rho0 + 2 * tiny)
    consistent = _consistent(lo, hi, x - rho, x + rho, slots)
    if np.any(ok & ~consistent):
        jumped = np.flatnonzero(ok & ~consistent)
        if not retry:
            _refuse(b, c[jumped[0]], "the assembly mode of the region's centre cannot be "
                                     "followed (a Type 2 singularity is near)")  # fmt: skip
        again = state.copy()
        again[jumped, nX] = np.maximum(again[jumped, nX], 2)  # follow them from slot 0
        return evaluate_loop_boxes(b, lo, hi, again, retry=False, enough=enough)
    sok, Mm, Mr, taylor, inv = _sensitivity(b, Kmid, Krad, c, r, parts)
    good = ok & sok
    WM = np.einsum("ij,mjl->mil", b.weights, np.where(good[:, None, None], Mm, 0.0))
    lin = _worst(WM, b.tolerances, b.groups)
    spread = np.where(good[:, None, None], Mr, 0.0) @ b.tolerances  # |M_r| Δ, (m, nX)
    extra = np.linalg.norm(spread @ np.abs(b.weights).T, axis=1)
    margin = ROUNDING * np.linalg.norm(b.weights, 2) * (np.linalg.norm(Mm, axis=1) @ b.tolerances)
    upper = np.where(good, (lin + extra) * (1 + ROUNDING) + np.nan_to_num(margin), np.inf)
    lower, pose, corner = _samples(b, lo, hi, x, (Jc, Jq), good, (Kmid - Krad, Kmid + Krad),
                                   taylor)  # fmt: skip
    target = b.target if enough is None else min(b.target, enough)  # a leaf's bound
    open_ = good & (upper > target) & (lower <= b.target)  # neither a leaf nor violated
    if taylor is not None and open_.any():
        sub = tuple(t[open_] for t in taylor)
        upper[open_] = np.minimum(upper[open_], _vertex_bound(b, sub, good[open_], nX))
    # the costlier second-order form where still open and A varies little enough over the
    # sub-box (‖|I − C A|‖∞ = e) for it to gain: at e ≈ 0.6 it gains nothing on a hexapod
    again = open_ & (upper > target) & (inv[2] < _SECOND_E)
    if taylor is not None and again.any() and _second_order_form(b):
        sub = _second_order(b, (x[again], c[again]), (Mm[again], Mr[again]),
                            tuple(t[again] for t in taylor), tuple(v[again] for v in inv))
        upper[again] = np.minimum(upper[again], _vertex_bound(b, sub, good[again], nX))
    split = _split(b, r, Jq, Jc, taylor, good) if var else np.zeros(m, int)
    kids = _children(b, ok, x, (c, pmid - prad, pmid + prad), slots)
    return BoxBatch(upper, lower, pose, corner, split, kids)


def _vertex_bound(b: LoopBounds, taylor: tuple, good: NDArray, nX: int) -> NDArray:
    """The error bound of a sub-box from the affine model of ``M`` in the poses:
    ``e = (M₀ + Σ_k ∂M_k (q_k − c_k)) (s∘Δ) + ρ``, the affine part's norm convex in ``q``, so
    its largest value over the sub-box is at a vertex (exact corner search at each), and
    ``|ρ| ≤ (M₀_r + Σ_k ∂M_rad,k w_k + Σ_X |∂M_X| w_X) Δ`` (``∂M`` enclosed over the whole
    sub-box, ``∂M_k`` its mid): a gap second order in the sub-box's size.  ∞ where not
    ``good``."""
    M0m, M0r, Dm, Dr, w = taylor
    var = [nX + j for j in b.varying]  # the pose coordinates that vary, among z = (X, q)
    m, V = len(M0m), _vertices(len(var))
    slopes = Dm[..., var] * w[:, None, None, var]  # (m, nX, ny, d)
    Mv = M0m[:, None] + np.einsum("milk,vk->mvil", slopes, V)  # (m, V, nX, ny)
    WMv = np.einsum("ij,mvjl->mvil", b.weights, Mv).reshape(m * len(V), -1, Mv.shape[-1])
    ok = good & np.all(np.isfinite(M0r), axis=(1, 2))
    WMv = np.where(np.repeat(ok, len(V))[:, None, None], WMv, 0.0)
    top = _worst(WMv, b.tolerances, b.groups).reshape(m, len(V)).max(axis=1)
    fixed = [k for k in range(w.shape[1]) if k not in var]  # X, and poses that do not vary
    rho = M0r + np.einsum("milk,mk->mil", Dr[..., var], w[:, var])
    rho += np.einsum("milk,mk->mil", np.abs(Dm[..., fixed]) + Dr[..., fixed], w[:, fixed])
    rest = np.linalg.norm((rho @ b.tolerances) @ np.abs(b.weights).T, axis=1)
    size = np.linalg.norm(np.abs(Mv).max(axis=1), axis=1) @ b.tolerances
    margin = ROUNDING * np.linalg.norm(b.weights, 2) * size
    return np.where(ok, (top + rest) * (1 + ROUNDING) + np.nan_to_num(margin), np.inf)


def _second_order_form(b: LoopBounds) -> bool:
    """Whether the mechanism's partials on enclosures also take jets of balls."""
    return (b.mechanism.closure_partials is not None
            and getattr(b.mechanism.closure, "second_order", True))  # fmt: skip


def _second_order(b: LoopBounds, centre, M: tuple, taylor: tuple, inv: tuple) -> tuple:
    """``taylor`` with ``∂M/∂q_k`` (the varying poses) enclosed over the sub-box as its value
    at the centre ``(x̃, c)`` (over ``T``) plus ``Σ_j |∂²M/∂z_j ∂q_k| w_j``, intersected with
    the enclosure over the box: the vertex bound's remainder becomes third order in the
    sub-box's size where the box's enclosure of ``∂M`` kept it second order with the
    dependency's overestimate (40× the variation on a hexapod's sub-boxes).  From
    ``A ∂_j∂_k M = −(∂_jA ∂_kM + ∂_kA ∂_jM + ∂_j∂_kA M + ∂_j∂_kG)`` (:func:`_second_term`),
    ``∂²P`` from the closure's partials evaluated on jets of balls
    (:mod:`mechtol.certification.jets`); ``∂_kM`` enters its own bound, so the form is taken
    :data:`_SECOND` times, each from the tighter ``∂M`` the last one gave."""
    from .jets import Jet

    (x, c), (Mm, Mr) = centre, M
    M0m, M0r, Dm, Dr, w = taylor
    Cinv, E, e = inv
    nX, nq = x.shape[1], c.shape[1]
    n, var = nX + nq, list(b.varying)
    cols = [nX + k for k in var]
    f = b.mechanism.closure_partials
    y = Ball(b.nominal, np.broadcast_to(b.tolerances, b.nominal.shape))
    Pc = f(Ball.seeded(x, np.zeros_like(x), 0, n), Ball.seeded(c, np.zeros_like(c), nX, n), y)
    P0r = Pc.r + 2.0**-50 * np.abs(Pc.m)
    ok0, Mcm, Mcr, inv0 = _solved(Pc.m[..., :nX], P0r[..., :nX], Pc.m[..., nX:], P0r[..., nX:],
                                  None)  # fmt: skip
    _, _, Dcm, Dcr, _ = _taylor((Pc.m, P0r, Pc.dm, Pc.dr, w), (Mcm, Mcr), inv0, nX)
    seed = np.zeros((len(c), nq, len(var)))
    seed[:, var, np.arange(len(var))] = 1.0
    tq = Ball(seed, 0.0, np.zeros((*seed.shape, n)), np.zeros((*seed.shape, n)))
    J = f(Jet(Ball.seeded(x, w[:, :nX], 0, n)), Jet(Ball.seeded(c, w[:, nX:], nX, n), tq), y)
    Dm, Dr = Dm.copy(), Dr.copy()
    remainder = _second_term(J, (Mm, Mr), (Cinv, E, e), (w, cols))
    for _ in range(_SECOND):  # each pass from the tighter ∂M the last one gave
        R = remainder(Dm, Dr)
        fine = ok0[:, None, None, None] & np.isfinite(R)
        before = Dr[..., cols].sum()
        Dm[..., cols], Dr[..., cols] = _meet(
            (Dm[..., cols], Dr[..., cols]),
            (Dcm[..., cols], np.where(fine, Dcr[..., cols] + R, np.inf)))  # fmt: skip
        if not Dr[..., cols].sum() < 0.98 * before:  # no pass will gain much more
            break
    return M0m, M0r, Dm, Dr, w


def _second_term(J, M: tuple, inv: tuple, where: tuple):
    """``D ↦ Σ_j |∂²M/∂z_j ∂q_k| w_j`` over the sub-box (m, nX, ny, k) given ``∂M ∈ D``:
    ``−A⁻¹ B_jk`` with ``B_jk = ∂_jA ∂_kM + ∂_kA ∂_jM + ∂_j∂_kA M + ∂_j∂_kG``, each product's
    first factor preconditioned by ``C`` before absolute values (``|C ∂A_m| ∂M_r``, not
    ``|C| |∂A_m| ∂M_r``: the wrapped form made the pass a near-identity on a hexapod's
    ``∂M``) and ``A⁻¹ − C`` by the Neumann series on ``|C B|`` (:func:`_neumann`).  What does
    not depend on ``D`` is formed once."""
    (Mm, Mr), (Cinv, E, e), (w, cols) = M, inv, where
    nX = Mm.shape[1]
    Am, Ar = J.v.dm[..., :nX, :], J.v.dr[..., :nX, :]  # ∂A over the box (m, nX, nX, n)
    Hm, Hr = J.t.dm, J.t.dr  # ∂²[A | G] (m, nX, nX + ny, k, n)
    absC = np.abs(Cinv)

    def left(am, ar):  # C a_m, |C| a_r, |C| |a_m| + |C| a_r: (mid, rad, rounding scale)
        Car = _left(absC, ar)
        return _left(Cinv, am), Car, _left(absC, np.abs(am)) + Car

    def times(Ca, bm, br, order):  # C (a_m ± a_r)(b_m ± b_r)
        big = np.abs(bm) + br
        return (_inner(Ca[0], bm, order),
                _inner(np.abs(Ca[0]), br, order) + _inner(Ca[1], big, order),
                _inner(Ca[2], big, order))  # fmt: skip

    A0, A1 = left(Am, Ar), left(Am[..., cols], Ar[..., cols])
    fixed = times(left(Hm[:, :, :nX], Hr[:, :, :nX]), Mm, Mr, (0, 1, 4, 2, 3))
    G = left(Hm[:, :, nX:], Hr[:, :, nX:])
    fixed = tuple(f + g for f, g in zip(fixed, G))
    def bound(Dm: NDArray, Dr: NDArray) -> NDArray:
        t0 = times(A0, Dm[..., cols], Dr[..., cols], (0, 1, 3, 4, 2))
        t1 = times(A1, Dm, Dr, (0, 1, 3, 2, 4))
        CBm, CBr, scale = (f + a + b for f, a, b in zip(fixed, t0, t1))
        V = np.abs(CBm) + CBr * (1 + 1e-12) + 32 * nX * 2.0**-52 * scale  # ⊇ |C B|
        H = V + _neumann(E, e, V)
        m = len(H)
        return (H.reshape(m, -1, H.shape[-1]) @ w[..., None]).reshape(H.shape[:-1]) * (1 + 1e-10)

    return bound


def _left(A: NDArray, B: NDArray) -> NDArray:
    """``A B`` per sub-box over ``B``'s second axis, the rest kept: (m, i, a) (m, a, …)."""
    return (A @ B.reshape(len(B), B.shape[1], -1)).reshape(A.shape[:2] + B.shape[2:])


def _inner(a: NDArray, b: NDArray, order: tuple) -> NDArray:
    """``Σ_b a[m, i, b, …] b[m, b, …]``, axes (m, i, a's rest, b's rest) put in ``order``."""
    m, i, k = a.shape[:3]
    A = np.moveaxis(a, 2, -1).reshape(m, -1, k)
    out = (A @ b.reshape(m, k, -1)).reshape(m, i, *a.shape[3:], *b.shape[2:])
    return out.transpose(order)


def _worst(M: NDArray, d: NDArray, groups=None) -> NDArray:
    """``max_s ‖M (s∘Δ)‖`` of many matrices, or an upper bound: over the groups' few
    directions where the columns are grouped (exact for parallel columns), else exact: the
    angular sweep (``O(l²)`` each) where there are too many columns to enumerate, the
    corner search otherwise."""
    from ..tolerancing.corners import AngularSweep
    from .bounds import BRUTE_FORCE_UP_TO

    if groups is not None:
        return grouped_worst(M, d, groups)
    if M.shape[2] <= BRUTE_FORCE_UP_TO or M.shape[1] < 3:
        return worst_corners(M, d)[0]
    return AngularSweep(M).worst(d)[0]


def _split(b: LoopBounds, r: NDArray, Jq: NDArray, Jc: NDArray, taylor=None,
           good=None) -> NDArray:  # fmt: skip
    """The coordinate each sub-box is bisected along: the one that moves the solution most
    (``r_j ‖∂X/∂q_j‖``); where the solution does not move (a closure whose unknowns are the
    errors, 0 at every pose), the one whose term of the vertex bound's gap is largest
    (``‖ |W| ∂M_rad,j w_j Δ ‖``, second order in the sub-box's size: halving it quarters
    the term), or without that, the widest relative to the region (round-robin)."""
    var = list(b.varying)
    motion = (r * np.linalg.norm(Jq, axis=1))[:, var]
    size = (np.abs(Jc) @ b.tolerances).max(axis=1)  # the errors' size
    relative = (r / np.where(b.widths > 0, b.widths, np.inf))[:, var]
    still = motion.max(axis=1) <= 1e-6 * size
    pick = np.where(still, np.argmax(relative, axis=1), np.argmax(motion, axis=1))
    if taylor is not None:
        Dr, w = taylor[3], taylor[4]
        nX = Jc.shape[1]
        cols = [nX + j for j in var]
        spread = Dr[..., cols] * w[:, None, None, cols]
        vary = np.linalg.norm(np.einsum("ij,mjlk,l->mik", np.abs(b.weights), spread,
                                        b.tolerances), axis=1)  # fmt: skip
        known = good & np.all(np.isfinite(vary), axis=1) & (vary.max(axis=1) > 0)
        pick = np.where(still & known, np.argmax(np.nan_to_num(vary), axis=1), pick)
    return np.array(var)[pick]


def _follow(b: LoopBounds, start, x, end, steps: int) -> tuple[NDArray, NDArray]:
    return b.mechanism.follow(start, x, end, b.nominal, steps)


def _centres(b: LoopBounds, c, state, careful: bool) -> NDArray:
    """The solution at each centre: Newton from the parent's solution when the parent passed
    its Krawczyk test (one slot); else, or where Newton fails, followed from the parent's
    centre (the last slot) in 4 steps; on a retry followed from the first slot (the centre
    of the last sub-box that passed, on the certified branch) in 128.  A centre still
    unsolved is refused (no assembly there)."""
    guess, (count, P, S_lo, S_hi) = _unpack(b, state)
    x, conv = b.mechanism.solve(c, b.nominal, guess)
    redo = np.flatnonzero((count >= 2) | (~conv & (count > 0)))
    if redo.size:
        k = np.zeros_like(redo) if careful else count[redo] - 1
        start, x0 = P[redo, k], (S_lo[redo, k] + S_hi[redo, k]) / 2
        x[redo], conv[redo] = _follow(b, start, x0, c[redo], 128 if careful else 4)
    if not conv.all():
        _refuse(b, c[np.flatnonzero(~conv)[0]], "the loop does not close (no assembly there)")
    return x


def _children(b, ok, x, centre, slots: _Slots) -> NDArray:
    """The state the halves of each sub-box start from: a sub-box whose Krawczyk test held
    passes only its centre's solution; a failed one adds it to the slots it received.
    ``centre`` is each centre with its solution box ``(c, s_lo, s_hi)``."""
    c, s_lo, s_hi = centre
    count, P, S_lo, S_hi = slots.count, slots.P.copy(), slots.lo.copy(), slots.hi.copy()
    count = np.where(ok, 0, count)
    full = count >= SLOTS
    if full.any():
        i = int(np.flatnonzero(full)[0])
        _stuck(b, c[i : i + 1], x[i : i + 1])
    rows = np.arange(len(x))
    P[rows, count], S_lo[rows, count], S_hi[rows, count] = c, s_lo, s_hi
    return _pack(x, count + 1, P, S_lo, S_hi)


def loop_error(b: LoopBounds, pose, corner, steps: int = 64) -> float:
    """The full-model error at ``pose`` with ``corner``, re-evaluated independently of the
    sub-boxes: the nominal solution followed from the region's centre in ``steps`` Newton
    continuations (staying in the certified assembly mode), then Newton for the corner."""
    q = np.asarray(pose, dtype=float)[None]
    x, ok = _follow(b, b.center[None], b.root[None], q, steps)
    if not ok[0]:
        return float("nan")
    s = np.asarray(corner, dtype=float)
    return float(_errors(b, q, s[None], x)[0])


def _enclosable(b: LoopBounds, x, c) -> NDArray[np.bool_]:
    """At each pose ``c`` alone (radius 0), whether the Krawczyk test holds over the whole
    tolerance box for one of a few radii of the solution's ball (the box is never
    subdivided: where this fails, no sub-box around ``c`` can pass)."""
    Y, J, _, _ = _point(b, x, c)
    base = (np.abs(J) @ b.tolerances[:, None])[..., 0]
    ok = np.zeros(len(c), bool)
    for f in (1.5, 2.0, 4.0, 8.0):
        ok |= _krawczyk(b, x, Y, c, np.zeros_like(c), b.tolerances, f * base)[0]
    return ok


class PoseRefusal(InputError):
    """A certification refused at a pose: ``name``, what (``head``), the pose (SI) and why
    (``tail``), so that a study can state the pose in its own units and place."""

    def __init__(self, name: str, head: str, pose, tail: str) -> None:
        self.name, self.head, self.tail = name, head, tail
        self.pose = np.asarray(pose, dtype=float).ravel()
        super().__init__(f"{name}: {head} at q = {_fmt(self.pose)} (rad or m){tail}")


def _too_large(b: LoopBounds, c) -> InputError:
    return PoseRefusal(b.mechanism.name, "certify cannot enclose the loop over the whole "
                       "tolerance box", c, ": the tolerances are too large for its "
                       "linearisation there; certify smaller ones")  # fmt: skip


def _stuck(b: LoopBounds, c, x) -> None:
    """:data:`SLOTS` failed tests in a row at ``c``: the tolerance box itself cannot be
    enclosed there (the same test on the pose alone fails; it is not subdivided), or the
    poses around ``c`` come too close to a singularity or the workspace's boundary."""
    if not _enclosable(b, x, c)[0]:
        raise _too_large(b, c[0])
    _refuse(b, c[0], f"{SLOTS} bisections could not isolate the assembly mode: a Type 2 "
                     "singularity or the workspace's boundary is near")  # fmt: skip


def _refuse(b: LoopBounds, q, why: str) -> None:
    raise PoseRefusal(b.mechanism.name, "certify refuses the region:", q,
                      f" {why}; give a region inside one assembly mode's singularity-free "
                      "workspace")  # fmt: skip
