"""Rigorous enclosures of a serial chain's worst tool error over a box of joint values.

Every joint variable and every geometric parameter of a :class:`~mechtol.Chain` is the value
``v`` of one elementary transform, and a vector ``V`` carried rigidly by the transforms after
a rotation ``f`` turns with it: ``∂V/∂v_f = u_f × V`` (a translation moves points, never
vectors).  So, with ``g_s = ∂E/∂v_s`` (``u_s`` or ``u_s × (E − o_s)``, see
:mod:`mechtol.kinematics.chains`) and the transforms sorted base to tip, ``a₁ ≤ … ≤ a_m``,

    ∂ᵐE / ∂v_{a₁} … ∂v_{a_m} = u_{a₁} × (u_{a₂} × ( … × g_{a_m}))    (eq. 1)

when ``a₁ … a_{m−1}`` are rotations, and 0 otherwise.  Hence ``‖∂ᵐE‖ ≤ sup ‖g_{a_m}‖``,
which is at most 1 for a translation and, for a rotation, the largest distance from the tool
to the frame the rotation acts in: the sum of the largest magnitudes of the translations from
there to the tip (:func:`levers`), a bound valid for every pose of the region and every
point of the tolerance box.

Per sub-box ``B = c ± r`` of the region, with ``δ`` in the tolerance box ``|δ| ≤ Δ`` and
``e(q, δ) = f(q, x₀ + δ) − f(q, x₀)`` the full-model error (:func:`evaluate_boxes`):

    ‖W e‖ ≤ max over t ∈ vert(r), corners s of
                ‖W (J(c) + Σ_i t_i r_i ∂_i J(c) + Σ_{i<k} t_i t_k r_i r_k ∂²_ik J(c)) (s∘Δ)‖
            + ½ Σ_i r_i² N_ii + ⅙ Σ_ikl r_i r_k r_l T_ikl + ρ                        (eq. 2)

The first term is exact for the part of ``J(q) δ`` that is affine in each ``q_i − c_i``
(the linear terms and the cross terms of the second order: a function of ``(t, δ)`` affine
in each ``t_i`` and in ``δ`` has a norm convex in each, so it peaks at vertices of both
boxes); ``N_ii = max_s ‖W ∂²J/∂q_i²(c) (s∘Δ)‖`` is the rest of the second-order term at the
centre (eq. 1, ``m = 3``, exact), ``T_ikl = ‖W‖ Σ_j Δ_j sup_B ‖∂³J_j/∂q_i∂q_k∂q_l‖``
bounds the Taylor remainder in ``q`` (eq. 1, ``m = 4``, with ``sup_B ‖g_s‖`` of the sub-box) and
``ρ = ½ ‖W‖ Σ_jk Δ_j Δ_k sup ‖∂²f/∂x_j∂x_k‖`` the remainder in ``δ`` (eq. 1, ``m = 2``).
"""

from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError
from ..kernels import cross_rows
from ..tolerancing.corners import AngularSweep, all_corners
from .region import Region

__all__ = ["BRUTE_FORCE_UP_TO", "ROUNDING", "BoxBatch", "ChainBounds", "evaluate_boxes",
           "invariant_joints", "levers", "worst_corners"]  # fmt: skip

BRUTE_FORCE_UP_TO = 14  # tolerances: every corner is visited (2^13 ± pairs), no oracle needed
#: Relative rounding margin: of the bound itself, and of Σ Δ_j sup‖∂f/∂x_j‖ (absolute).
ROUNDING = 1e-8
_INFLATE = 1e-12  # sub-box half-widths are widened by this (relative): c ± r covers [lo, hi]
_CHUNK = 1 << 18  # floats per corner product: bounded memory
# the rounding of the cubic's normalised determinant at most (about 4,500 ulps), times
# 1 + q/p: the entries of S − qI carry the rounding of S's, q/p times their own size
_CUBIC = 1e-12


def levers(chain, names, tolerances, region: Region) -> NDArray[np.float64]:
    """``sup ‖g_s‖`` for every transform ``s`` (eq. 1): 1 for a translation; for a rotation the
    sum over the translations from ``s`` to the tip of ``|nominal| + Δ + max |q|``."""
    tol = dict(zip(names, tolerances))
    qmax = np.maximum(np.abs(region.lo), np.abs(region.hi))
    size = []
    for t in chain.transforms:
        v = 0.0 if t.parameter is None else abs(chain.values[t.parameter])
        v += tol.get(t.parameter, 0.0) if t.parameter is not None else 0.0
        if t.joint is not None:
            v += qmax[t.joint]
        size.append(v if t.kind == "T" else 0.0)
    reach = np.cumsum(np.array(size)[::-1])[::-1]  # translations from s to the tip
    kinds = np.array([t.kind == "R" for t in chain.transforms])
    return np.where(kinds, reach, 1.0) * (1 + ROUNDING)


def invariant_joints(chain, names, rows, weights=None) -> tuple[int, ...]:
    """Joints that cannot change the error's norm: upstream of every toleranced transform (or
    in the first one, whose toleranced zero adds to the joint), a
    translation (the error does not move) or a rotation that turns the error rigidly while
    the norm is rotation-invariant (all three rows with ``W ∝ I``; or, with every transform
    up to it about or along z so that the rotation is about the base z, a norm that such
    rotations keep: ``WᵀW`` a multiple of the identity in x, y and not coupling them with z,
    e.g. ``diag(a, a, b)``)."""
    first = min(i for i, t in enumerate(chain.transforms) if t.parameter in set(names))
    n = len(rows)
    W = np.eye(n) if weights is None else np.asarray(weights, dtype=float)
    W = W if W.ndim == 2 else np.diag(W)
    M = W.T @ W  # ‖W e‖² = eᵀ M e
    whole = tuple(rows) == (0, 1, 2) and np.array_equal(M, M[0, 0] * np.eye(3))
    planar = tuple(rows) in ((0, 1), (0, 1, 2)) and M[0, 0] == M[1, 1] and M[0, 1] == 0 and (
        n == 2 or (M[0, 2] == 0 and M[1, 2] == 0))  # fmt: skip
    out, about_z = [], True
    # the first toleranced transform's own joint too: R(q + θ + δθ) = R(q) R(θ + δθ) (and
    # T(q + d + δd) = T(q) T(d + δd)) turns or moves the error of everything after it rigidly
    for t in chain.transforms[: first + 1]:
        about_z &= t.axis == (0.0, 0.0, 1.0)
        if t.joint is not None and (t.kind == "T" or whole or (planar and about_z)):
            out.append(t.joint)
    return tuple(out)


def _derivative_bound(kinds, lever, ops) -> float:
    """Bound of ``‖∂ᵐE/∂v_{ops}‖`` (eq. 1): 0 unless all but the last are rotations."""
    ops = sorted(ops)
    return float(lever[ops[-1]]) if all(kinds[a] for a in ops[:-1]) else 0.0


@dataclass(frozen=True, eq=False)
class ChainBounds:
    """What a batch of sub-boxes needs, built once per certification (picklable).

    Attributes
    ----------
    chain : Chain
        The robot.
    names : tuple of str
        Chain parameters of the toleranced variables, in order.
    rows : tuple of int
        Position components that are outputs (``axes``).
    tolerances : ndarray, shape (l,)
        Half-widths Δ (SI).
    weights : ndarray, shape (n, n)
        ``W`` of the requirement ``‖W δf‖ ≤ C`` (identity when unweighted).
    varying : tuple of int
        Joints that vary over the region.
    lever : ndarray, shape (ops,)
        ``sup ‖g_s‖`` of every transform over the region and the tolerance box (eq. 1).
    fourth : ndarray, shape (d, d, d, ops)
        ``T_ikl = Σ_s fourth[i, k, l, s] sup_B ‖g_s‖`` (eq. 2, over the varying joints),
        ``‖W‖`` included: the Δ-weighted count of the derivatives ``∂³J_j/∂q_i∂q_k∂q_l``
        whose last transform is ``s``.  With ``mix``, shape ``(d, d, d, d, ops)``: the
        count of the fourth derivatives, the remainder after the exact third order.
    downstream : ndarray of bool, shape (ops, d)
        Whether varying joint ``i`` acts after transform ``s`` (only those change
        ``‖E − o_s‖``).
    remainder : float
        ``ρ`` of eq. 2, times ``‖W‖``.
    margin : float
        Absolute rounding margin (m): ``ROUNDING × ‖W‖ Σ_j Δ_j sup ‖∂f/∂x_j‖``, plus 64 ulps
        of the reach (the rounding of the full model's difference itself).
    joint_ops, param_ops : tuple
        Transform of each joint; transforms of each variable.
    mix : ndarray, shape (l, g), optional
        The variables' deviations as the image ``mix @ γ`` of ``g`` independent contributors
        ``|γ| ≤ widths`` (a calibrated robot: its residual deviations, linear in the
        deviations as built and the measurement noise); the error is then the linear
        model ``J(q) mix γ``, exact in the joints (``ρ = 0``), and ``tolerances`` bound
        ``|mix| widths``.
    widths : ndarray, shape (g,), optional
        The contributors' half-widths, with ``mix``.
    """

    chain: object
    names: tuple[str, ...]
    rows: tuple[int, ...]
    tolerances: NDArray[np.float64]
    weights: NDArray[np.float64]
    varying: tuple[int, ...]
    lever: NDArray[np.float64]
    fourth: NDArray[np.float64]
    downstream: NDArray[np.bool_]
    remainder: float
    margin: float
    joint_ops: tuple[int, ...]
    param_ops: tuple[tuple[int, ...], ...]
    mix: NDArray[np.float64] | None = None
    widths: NDArray[np.float64] | None = None

    @property
    def corner_widths(self) -> NDArray[np.float64]:
        """Half-widths of what the corners sign: the contributors with ``mix``, else the
        tolerances."""
        return self.tolerances if self.widths is None else self.widths

    @classmethod
    def build(cls, chain, names, rows, tolerances, region: Region, weights=None, *,
              mix=None, widths=None) -> ChainBounds:  # fmt: skip
        """The constants of eq. 2 for ``chain`` with ``names`` toleranced by ``tolerances``
        (or by the contributors ``widths`` through ``mix``, see the attributes)."""
        if chain.coupled:  # the enclosures take each joint variable in one transform
            raise InputError(f"{chain.name}: a joint on the path mimics another (coupled "
                             "joints); certification does not cover coupled joints yet: "
                             "validate at sampled poses instead")  # fmt: skip
        region.check(chain.dof)
        d = np.asarray(tolerances, dtype=float)
        if mix is not None:  # each variable's deviation is bounded by |mix| widths
            mix, widths = np.asarray(mix, dtype=float), np.asarray(widths, dtype=float)
            d = (np.abs(mix) @ widths) * (1 + ROUNDING)
        n = len(rows)
        W = np.eye(n) if weights is None else np.asarray(weights, dtype=float)
        W = np.diag(W) if W.ndim == 1 else W
        if W.shape != (n, n):
            raise InputError(f"weights are {W.shape} for {n} position outputs")
        wn = float(np.linalg.norm(W, 2)) * (1 + ROUNDING)
        kinds = [t.kind == "R" for t in chain.transforms]
        lever = levers(chain, names, d, region)
        jops = tuple(next(i for i, t in enumerate(chain.transforms) if t.joint == j)
                     for j in range(chain.dof))  # fmt: skip
        pops = tuple(tuple(i for i, t in enumerate(chain.transforms) if t.parameter == p)
                     for p in names)  # fmt: skip
        var = region.varying
        # the Taylor remainder's order in q: the third (eq. 2), or with mix the fourth, the
        # third being exact at the centre (a calibrated robot's residual deviations cancel
        # in J(q) T, not in their bounds |T| widths)
        order = 3 if mix is None else 4
        F = np.zeros((len(var),) * order + (len(kinds),))
        for idx in itertools.product(range(len(var)), repeat=order):
            for dj, ops in zip(d, pops):
                for o in ops:
                    last = sorted([jops[var[a]] for a in idx] + [o])
                    if all(kinds[t] for t in last[:order]):  # eq. 1: else zero
                        F[(*idx, last[order])] += dj
        down = np.array([[jops[i] > t for i in var] for t in range(len(kinds))], bool)
        rho = 0.0 if mix is not None else 0.5 * sum(  # the linear model has no remainder
            dj * dk * _derivative_bound(kinds, lever, (b, c)) for dj, oj in zip(d, pops)
            for dk, ok in zip(d, pops) for b in oj for c in ok)  # fmt: skip
        first = sum(dj * sum(lever[b] for b in ops) for dj, ops in zip(d, pops))
        # and the rounding of f(x₀ + δ) − f(x₀) itself: a few ulps of the reach, which a
        # parameter of (almost) no effect would otherwise leave above the bound
        reach = float(np.max(lever, initial=1.0))
        margin = wn * (ROUNDING * first + 64 * np.finfo(float).eps * reach)
        return cls(chain, tuple(names), tuple(rows), d, W, var, lever, F * wn,
                   down.reshape(len(kinds), len(var)), rho * wn, margin, jops, pops, mix,
                   widths)  # fmt: skip


@dataclass(frozen=True)
class BoxBatch:
    """Eq. 2 on a batch of sub-boxes, with the best full-model sample of each.

    Attributes
    ----------
    upper : ndarray, shape (m,)
        Rigorous upper bound of the worst weighted error over each sub-box (m).
    lower : ndarray, shape (m,)
        Largest full-model error sampled in it (m): at the centre and the vertices, each at
        the worst corner (both signs) of its linear model.
    pose : ndarray, shape (m, dof)
        Where ``lower`` was found.
    corner : ndarray of int8, shape (m, l)
        With which corner.
    split : ndarray of int, shape (m,)
        The joint to bisect: the largest
        ``r_i (Σ_j Δ_j ‖∂_i J_j‖ + Σ_k N_ik r_k + ½ Σ_kl T_ikl r_k r_l)``.
    state : ndarray, shape (m, w), optional
        What the halves of each sub-box start from (closed loops: the solution to continue
        from and the assembly-mode checks they owe); None for a chain.
    """

    upper: NDArray[np.float64]
    lower: NDArray[np.float64]
    pose: NDArray[np.float64]
    corner: NDArray[np.int8]
    split: NDArray[np.int_]
    state: NDArray[np.float64] | None = None


def _jacobians(b: ChainBounds, c: NDArray, first_only: bool = False):
    """At the poses ``c`` (nominal parameters): ``W ∂E/∂x`` ``(m, n, l)``, its first and
    second derivatives in the varying joints ``(m, d, n, l)`` and ``(m, d, d, n, l)`` (eq. 1
    with ``m = 2, 3``), and the distances ``‖E − o_s‖`` ``(m, ops)`` from the tool to every
    transform's frame; only the first with ``first_only``.  With ``b.mix``, the
    derivatives are of ``W ∂E/∂x · mix`` (columns: the contributors)."""
    s = b.chain._forward_pass(c, None)
    kinds = [t.kind == "R" for t in b.chain.transforms]
    g = {}

    def grad(i):  # ∂E/∂v_i: u_i (translation) or u_i × (E − o_i) (rotation)
        if i not in g:
            u = s.axes[i]
            g[i] = cross_rows(u, s.position - s.origins[i]) if kinds[i] else u
        return g[i]

    def nested(ops):  # eq. 1: u_a1 × (… × g_am), or None when it vanishes
        ops = sorted(ops)
        if not all(kinds[t] for t in ops[:-1]):
            return None
        v = grad(ops[-1])
        for t in reversed(ops[:-1]):
            v = cross_rows(s.axes[t], v)
        return v

    m, d, l = len(c), len(b.varying), len(b.names)
    jv = [b.joint_ops[i] for i in b.varying]
    J = np.stack([sum((grad(o) for o in ops), np.zeros((m, 3))) for ops in b.param_ops], -1)
    rows, W = list(b.rows), b.weights

    def mixed(X):  # the contributors' columns
        return X if b.mix is None else X @ b.mix

    WJ = mixed(np.einsum("ij,mjl->mil", W, J[:, rows]))
    if first_only:
        return WJ
    dJ, H = np.zeros((m, d, 3, l)), np.zeros((m, d, d, 3, l))
    third = None if b.mix is None else np.zeros((m, d, d, d, 3, l))
    for j, ops in enumerate(b.param_ops):
        for o in ops:
            for a in range(d):
                v = nested([jv[a], o])
                if v is not None:
                    dJ[:, a, :, j] += v
                for e in range(a, d):
                    v = nested([jv[a], jv[e], o])
                    if v is not None:
                        H[:, a, e, :, j] += v
                        if e != a:
                            H[:, e, a, :, j] += v
            if third is not None:
                for a, e, f in itertools.product(range(d), repeat=3):
                    v = nested([jv[a], jv[e], jv[f], o])
                    if v is not None:
                        third[:, a, e, f, :, j] += v
    dist = np.linalg.norm(s.position[None] - s.origins, axis=2).T
    out = (WJ, mixed(np.einsum("ij,majl->mail", W, dJ[:, :, rows])),
           mixed(np.einsum("ij,maejl->maeil", W, H[:, :, :, rows])), dist)  # fmt: skip
    if third is None:
        return out
    return (*out, mixed(np.einsum("ij,maefjl->maefil", W, third[..., rows, :])))


def _box_levers(b: ChainBounds, dist: NDArray, r: NDArray) -> NDArray:
    """``sup_B ‖g_s‖`` per sub-box ``(m, ops)``: ``‖E − o_s‖`` changes only with the joints
    after ``s``, each by at most its own lever per radian (or metre)."""
    kinds = np.array([t.kind == "R" for t in b.chain.transforms])
    joint = b.lever[[b.joint_ops[i] for i in b.varying]]  # (d,)
    grow = r @ (b.downstream * joint).T  # (m, ops)
    local = (dist + grow) * (1 + ROUNDING) + 1e-12  # 1e-12 m: the rounding of dist itself
    return np.where(kinds, np.minimum(b.lever, local), 1.0)


@functools.lru_cache(maxsize=8)
def half_corners(l: int) -> NDArray[np.int8]:
    S = all_corners(l)[: 2 ** (l - 1)]  # one of each ± pair
    S.setflags(write=False)
    return S


def worst_corners(M: NDArray, tolerances: NDArray) -> tuple[NDArray, NDArray[np.int8]]:
    """Exact ``max_s ‖M (s∘Δ)‖`` over the corners of the box for each ``M`` ``(K, n, l)``:
    every corner up to :data:`BRUTE_FORCE_UP_TO` variables, else the corner oracle."""
    K, n, l = M.shape
    if l <= BRUTE_FORCE_UP_TO:
        S = half_corners(l)
        D = (S * tolerances).T  # (l, C)
        arg = np.empty(K, dtype=np.int_)
        step = max(1, _CHUNK // (n * len(S)))
        for i in range(0, K, step):  # squared norms in place: np.linalg.norm is 10x slower
            E = M[i : i + step] @ D  # (k, n, C)
            sq = E[:, 0] * E[:, 0]
            for row in range(1, n):
                sq += E[:, row] * E[:, row]
            arg[i : i + step] = np.argmax(sq, axis=1)
        err = np.linalg.norm(np.einsum("knl,kl->kn", M, S[arg] * tolerances), axis=1)
        return err, S[arg]
    # the angular sweep: exact, and 4-13x faster than the candidate sets from 16 columns
    return AngularSweep(M).worst(np.asarray(tolerances, dtype=float))


def full_errors(b: ChainBounds, Q: NDArray, S: NDArray) -> NDArray:
    """Full-model weighted error ``‖W (f(q, x₀ + s∘Δ) − f(q, x₀))‖`` at pose ``Q[k]`` with
    corner ``S[k]``: shape (k,)."""
    over = {name: b.chain.values[name] + S[:, j] * b.tolerances[j]
            for j, name in enumerate(b.names)}  # fmt: skip
    rows = list(b.rows)
    dE = b.chain.forward(Q, over)[:, rows] - b.chain.forward(Q)[:, rows]
    return np.linalg.norm(dE @ b.weights.T, axis=1)


def zonotope_radius(G: NDArray, w: NDArray) -> NDArray:
    """An upper bound of ``max_s ‖G (s∘w)‖`` for every matrix of ``G`` ``(..., n, g)``
    without a corner search: with ``h_j = ‖G_j‖ w_j``, Cauchy–Schwarz on
    ``Σ_j |G_j w_j · u| = Σ_j √h_j · |G_j w_j · u| / √h_j`` gives
    ``√(Σ_j h_j · λ_max(Σ_j G_j G_jᵀ w_j² / h_j))`` — exact for parallel columns, never
    above ``Σ_j h_j`` (the triangle inequality's bound), about 15 % above the true radius
    for columns spread evenly in 3-D."""
    h = np.linalg.norm(G, axis=-2) * w  # (..., g)
    safe = np.where(h > 0, h, 1.0)
    Gw = G * (w / np.sqrt(safe))[..., None, :]
    S = Gw @ np.swapaxes(Gw, -1, -2)
    lam = _largest_eigenvalue(S) if S.shape[-1] == 3 else np.linalg.eigvalsh(S)[..., -1]
    return np.sqrt(np.maximum(h.sum(axis=-1) * np.maximum(lam, 0.0), 0.0)) * (1 + 1e-12)


def _largest_eigenvalue(S: NDArray) -> NDArray:
    """An upper bound of the largest eigenvalue of every symmetric ``S`` ``(..., 3, 3)``, in
    closed form, 9× faster than LAPACK on these sizes: the trigonometric solution of the
    characteristic cubic, ``q + 2p f(r)``, ``f(r) = cos(arccos(r)/3)``, ``q = tr S / 3``,
    ``p² = ‖S − qI‖²_F / 6``, ``r = det((S − qI)/p) / 2``.  The rounding moves ``r`` by
    less than ``δ = _CUBIC (1 + q/p)``, which moves ``f`` by at most ``δ max f'`` over
    ``[r − δ, r]`` (``f' = 1/(3 (3 − 4 sin²(arccos(r)/3)))``: 1/9 where the largest
    eigenvalue stands alone, as for parallel columns) and by ``½ √δ`` in any case (``f`` is
    ½-Hölder where the two largest meet): that is added.  ``S`` is first scaled by a power of
    two (exact) to entries below 2, and the result rounded up once scaled back."""
    # scaled by a power of two (exactly) to entries below 2: no squares underflow or overflow
    big = np.abs(S).max(axis=(-2, -1))
    two = np.ldexp(1.0, np.frexp(np.where(big > 0, big, 1.0))[1] - 1)[..., None, None]
    S = S / two
    a, b, c = S[..., 0, 0], S[..., 1, 1], S[..., 2, 2]
    d, e, f = S[..., 0, 1], S[..., 1, 2], S[..., 0, 2]
    q = (a + b + c) / 3
    a, b, c = a - q, b - q, c - q
    p = np.sqrt((a * a + b * b + c * c + 2 * (d * d + e * e + f * f)) / 6)
    safe = np.where(p > 0, p, 1.0)
    a, b, c, d, e, f = (x / safe for x in (a, b, c, d, e, f))
    r = np.clip((a * (b * c - e * e) - d * (d * c - e * f) + f * (d * e - b * f)) / 2, -1, 1)
    dr = _CUBIC * (1 + np.abs(q) / safe)  # S − qI loses digits where p ≪ q
    low = np.sin(np.arccos(np.maximum(r - dr, -1.0)) / 3) ** 2
    with np.errstate(divide="ignore"):
        slope = dr / (3 * np.maximum(3 - 4 * low, 0.0))
    moved = np.minimum(slope, 0.5 * np.sqrt(dr))
    lam = (q + 2 * p * (np.cos(np.arccos(r) / 3) + moved)) * (1 + 1e-12) * two[..., 0, 0]
    return np.nextafter(lam, np.inf)  # the scaling back rounds too (subnormal results)


def linear_errors(b: ChainBounds, Q: NDArray, S: NDArray) -> NDArray:
    """The linear model's weighted error ``‖W J(q) mix (s∘widths)‖`` at pose ``Q[k]`` with
    contributor corner ``S[k]`` (exact in the joints): shape (k,)."""
    out = np.empty(len(Q))
    step = max(1, _CHUNK // max(len(b.tolerances) * S.shape[1], 1))
    for i in range(0, len(Q), step):
        M = _jacobians(b, Q[i : i + step], first_only=True)
        out[i : i + step] = np.linalg.norm(
            np.einsum("knl,kl->kn", M, S[i : i + step] * b.corner_widths), axis=1)
    return out


def _vertices(d: int) -> NDArray:
    return all_corners(d).astype(float) if d else np.zeros((1, 0))


def _hessian_norms(H: NDArray, tolerances: NDArray) -> NDArray:
    """``max_s ‖H_ii (s∘Δ)‖`` for every varying joint ``i`` (exact corner search): ``(m, d)``
    (the squares of eq. 2; its cross terms are exact in the vertex matrices)."""
    m, d = H.shape[:2]
    if not d:
        return np.zeros((m, 0))
    i = np.arange(d)
    return worst_corners(H[:, i, i].reshape(-1, *H.shape[3:]), tolerances)[0].reshape(m, d)


def _samples(b: ChainBounds, lo, hi, V, S, Sc) -> tuple[NDArray, NDArray, NDArray]:
    """Full-model errors at the centre (its own worst corner) and at each vertex (its linear
    model's corner), both signs: the best ``(error, pose, corner)`` of each sub-box."""
    m, l = len(lo), S.shape[-1]
    c, var = (lo + hi) / 2, list(b.varying)
    Qv = np.repeat(c[:, None], len(V), axis=1)
    Qv[:, :, var] += V[None] * ((hi - lo) / 2)[:, var][:, None]
    Qv = np.clip(Qv, lo[:, None], hi[:, None])  # vertices in the box, exactly
    Q = np.concatenate([c[:, None], Qv], axis=1).reshape(-1, c.shape[1])
    Sall = np.concatenate([Sc[:, None], S.reshape(m, -1, l)], axis=1).reshape(-1, l)
    if b.mix is None:
        plus, minus = full_errors(b, Q, Sall), full_errors(b, Q, -Sall)
    else:  # the linear model at the pose itself (odd in the corner)
        plus = minus = linear_errors(b, Q, Sall)
    e = np.maximum(plus, minus).reshape(m, -1)
    idx = np.arange(m) * e.shape[1] + np.argmax(e, axis=1)
    sign = np.where(plus[idx] >= minus[idx], 1, -1)
    return e.max(axis=1), Q[idx], (Sall[idx] * sign[:, None]).astype(np.int8)


def evaluate_boxes(b: ChainBounds, lo: NDArray, hi: NDArray) -> BoxBatch:
    """Eq. 2 and the full-model samples on the sub-boxes ``[lo, hi]`` ``(m, dof)`` at once."""
    m, var = len(lo), list(b.varying)
    r = ((hi - lo) / 2)[:, var] * (1 + _INFLATE)
    A, dA, H, dist, *third = _jacobians(b, (lo + hi) / 2)
    V = _vertices(len(var))  # (2^d, d)
    w = b.corner_widths
    lev = _box_levers(b, dist, r)
    if b.mix is None:
        M = _vertex_matrices(r, V, A, dA, H)
        i = np.arange(len(var))
        Nd = _hessian_norms(H, w)  # (m, d): the squares' exact radii
        N = zonotope_radius(H, w)  # every pair's, for the split only
        N[:, i, i] = Nd
        T = np.einsum("iklt,mt->mikl", b.fourth, lev)
        rest = (np.einsum("mi,mi->m", r * r, Nd) / 2
                + np.einsum("mikl,mi,mk,ml->m", T, r, r, r) / 6)  # fmt: skip
    else:
        M, rest, N, T, split4 = _multiaffine(b, r, V, A, dA, H, third[0], lev)
    n, l = A.shape[1:]
    lin, S = worst_corners(M.reshape(-1, n, l), w)
    upper = (lin.reshape(m, -1).max(axis=1) + rest + b.remainder) * (1 + ROUNDING) + b.margin
    lower, pose, corner = _samples(b, lo, hi, V, S, worst_corners(A, w)[1])
    G1 = np.linalg.norm(dA, axis=2) @ w  # (m, d): first-order change per joint
    score = r * (G1 + np.einsum("mik,mk->mi", N, r) + np.einsum("mikl,mk,ml->mi", T, r, r) / 2)
    if b.mix is not None:  # the fourth order's share: a joint it alone grows must split too
        score += r * split4
    split = np.array(var)[np.argmax(score, axis=1)] if var else np.zeros(m, dtype=int)
    return BoxBatch(upper, lower, pose, corner, split)


def _vertex_matrices(r, V, A, dA, H) -> NDArray:
    """``A + Σ_i t_i r_i ∂_iA + Σ_{i<k} t_i t_k r_i r_k ∂²_ikA`` at every vertex ``t`` of
    each sub-box ``(m, 2^d, n, l)``: affine in each ``t_i``, so its norm over the sub-box
    peaks at a vertex (the cross terms of the second order are exact, not bounded)."""
    tr = V[None] * r[:, None]  # (m, 2^d, d): t_i r_i
    M = A[:, None] + np.einsum("mvd,mdnl->mvnl", tr, dA)
    for i, k in itertools.combinations(range(r.shape[1]), 2):  # ½ Σ_{i≠k} = Σ_{i<k}
        M += (tr[:, :, i] * tr[:, :, k])[..., None, None] * H[:, None, i, k]
    return M


def _multiaffine(b: ChainBounds, r, V, A, dA, H, third, lev):
    """A calibrated robot's sub-box terms: the Taylor polynomial's multi-affine part (every
    term in distinct joints, ``t_i t_k`` and ``t_i t_k t_l``) in the vertex matrices — affine
    in each ``t_i``, its norm peaks at a vertex, so this part is exact — and the rest (the
    squares and cubes of one joint, the fourth-order remainder) bounded: the vertex
    matrices ``(m, 2^d, n, g)``, the rest ``(m,)``, the second and third order's radii
    ``N, T`` and the fourth order's growth per joint ``(m, d)`` (for the split)."""
    w, d = b.corner_widths, r.shape[1]
    N, T = zonotope_radius(H, w), zonotope_radius(third, w)
    tr = V[None] * r[:, None]  # (m, 2^d, d): t_i r_i
    M = _vertex_matrices(r, V, A, dA, H)
    for i, k, j in itertools.combinations(range(d), 3):  # ⅙ Σ over the 6 orders
        M += (tr[:, :, i] * tr[:, :, k] * tr[:, :, j])[..., None, None] * third[:, None, i, k, j]
    i = np.arange(d)
    r2 = r * r
    Tiik = T[:, i, i, :] * (1 - np.eye(d))[None]  # (m, i, k), i ≠ k
    T4 = np.einsum("iklnt,mt->mikln", b.fourth, lev)
    rest = (np.einsum("mi,mi->m", r2, N[:, i, i]) / 2  # ½ r_i² t_i² H_ii, t_i² ≤ 1
            + np.einsum("mi,mk,mik->m", r2, r, Tiik) / 2  # ½ r_i² r_k t_i² t_k, i ≠ k
            + np.einsum("mi,mi->m", r2 * r, T[:, i, i, i]) / 6
            + np.einsum("mikln,mi,mk,ml,mn->m", T4, r, r, r, r) / 24)  # fmt: skip
    return M, rest, N, T, np.einsum("mikln,mk,ml,mn->mi", T4, r, r, r) / 6
