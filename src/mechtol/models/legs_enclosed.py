"""A platform on legs as ``certify`` encloses it: the legs' inverse kinematics enclosed over
a box of poses.

:class:`~mechtol.models.legs.LegsClosure` solves each leg's nominal posture ``θ⁰_i(q)`` per
pose (Newton's method on arrays, with continuation from ``home``).  Over a sub-box ``Q = c ±
r`` of poses, each leg's posture is enclosed by its own parametric Krawczyk test (a 3 × 3
system, the leg's inverse kinematics ``F_i(θ) = T_i(q) = p + R₀ a_i``) on its deviation
``u`` from the linear motion ``θ_lin(q) = θ_c + D_c (q − c)`` (``θ_c`` the posture at ``c``,
``D_c`` its slope there): with ``Y = ∂F_i/∂θ(θ_c)⁻¹`` and ``[U] = ±ρ``,

    K_u = −Y (F_i(θ_lin(Q)) − T_i(Q)) + (I − Y ∂F_i/∂θ(θ_lin(Q) + [U])) [U] ⊆ int [U]

proves that every pose of ``Q`` has exactly one posture in ``θ_lin(q) + [U]`` (the one
continued from ``θ_c``), that it lies in ``θ_lin(q) + K_u``, and that the leg is not singular
there.  The residual is second order in the sub-box's size (its mean-value form, from the
balls' derivatives by ``q``), and so is ``ρ``: the test holds on sub-boxes where one on
``θ`` itself, of first-order width, fails.  The posture's derivative ``∂θ⁰_i/∂q = ∂F_i/∂θ⁻¹
∂T_i/∂q`` is enclosed over ``K × Q`` as eq. 4 of ``certify`` encloses ``∂X/∂y``
(:func:`~mechtol.certification.closed._solved`), so that ``θ⁰`` enters the loop's 18
equations as a ball with its derivatives by the poses.  The loop's equations and their
partials are then written entry by entry
(:func:`~mechtol.kinematics.elementwise.chain_sweep`): certify's balls take them as they
take a hexapod's, on the same unknowns ``X`` (the errors).  A leg whose test fails returns
an unbounded enclosure: certify halves the sub-box, and refuses a region a leg cannot follow
(a singular leg in it) with the pose.

Examples
--------
>>> import numpy as np
>>> from mechtol.certification.balls import Ball
>>> from mechtol.models.hexapod import hexagon
>>> from mechtol.models.legs import legged_platform, ups_leg
>>> b, a = hexagon(0.5, 20), hexagon(0.3, 10)
>>> legs = [ups_leg(b[i], a[i], a[i] + [0, 0, 0.8]) for i in range(6)]
>>> mech = enclosed(legged_platform(legs, [[0, 0, 0.8, 0, 0, 0]]))
>>> Q = Ball(np.array([[0.0, 0.0, 0.8, 0.0, 0.0, 0.0]]), 1e-3)
>>> th = mech.closure.posture_balls(Q)[0]          # leg 1 over ±1 mm, ±1 mrad
>>> q = np.array([[1e-3, -1e-3, 0.8 + 1e-3, -1e-3, 1e-3, 1e-3]])
>>> exact = mech.closure.postures(q)[0, 0]
>>> bool(all(t.lo[0] <= v <= t.hi[0] for t, v in zip(th, exact)))
True
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from ..kinematics.closedloop import LoopMechanism
from ..kinematics.elementwise import chain_columns, chain_deviation, chain_sweep, chain_tip
from .hexapod import _rotate, _rpy
from .legs import JOINTS, LEGS, LegError, LegsClosure

__all__ = ["EnclosedLegsClosure", "enclosed"]

_TRIES = 5  # Krawczyk tests of a leg's posture per sub-box, ρ inflated between them


def _turned(g: list, w: list) -> list:
    """``R(g) w`` (Cayley) of three entries ``g`` and ``w``, entry by entry."""
    s = g[0] * g[0] + g[1] * g[1] + g[2] * g[2]
    gw = g[0] * w[0] + g[1] * w[1] + g[2] * w[2]
    cross = [g[1] * w[2] - g[2] * w[1], g[2] * w[0] - g[0] * w[2], g[0] * w[1] - g[1] * w[0]]
    return [((1 - s) * w[r] + 2 * g[r] * gw + 2 * cross[r]) / (1 + s) for r in range(3)]


def _matrix(entries: list) -> tuple[NDArray, NDArray]:
    """A 3 × 3 matrix of entries (floats or balls of (k,)) as ``(mid, rad)`` (k, 3, 3)."""
    from ..certification.balls import _lift

    balls = [[_lift(e) for e in row] for row in entries]
    k = max(b.m.shape[0] for row in balls for b in row if b.m.ndim)
    mid = np.stack([np.stack([np.broadcast_to(b.m, (k,)) for b in row], -1) for row in balls], 1)
    rad = np.stack([np.stack([np.broadcast_to(b.r, (k,)) for b in row], -1) for row in balls], 1)
    return mid, rad


@dataclass(frozen=True, eq=False)
class EnclosedLegsClosure(LegsClosure):
    """:class:`~mechtol.models.legs.LegsClosure` that also runs on certify's balls: the
    legs' postures enclosed over the poses' box (see the module), the loop's equations and
    their partials (:meth:`partials`) entry by entry.  Arrays take the legs' closure as it
    is."""

    encloses = True
    second_order = False  # its partials take balls, not jets of balls

    def __call__(self, X, q, y):
        if isinstance(X, np.ndarray) and isinstance(q, np.ndarray):
            return super().__call__(X, q, y)
        postures, failed = self._postures_over(q)
        pose = (q, _rpy(q), postures)
        return _unbounded(np.stack([e for i in range(LEGS) for e in self._leg_rows(i, X, pose, y)],
                                   axis=1), failed)  # fmt: skip

    def postures(self, q: NDArray) -> NDArray:
        """:meth:`LegsClosure.postures`, a leg that cannot reach a pose refused with the
        pose itself (certify's poses are its own points of the region, not the study's)."""
        from ..certification.closed import PoseRefusal

        try:
            return super().postures(q)
        except LegError as exc:
            if exc.pose is None:
                raise
            raise PoseRefusal("platform on legs", f"leg {exc.leg + 1} cannot reach its "
                              "platform joint", q[exc.pose], " from the home pose (out of "
                              "reach, or a singular leg on the way): certify a region the "
                              "legs reach") from None  # fmt: skip

    def posture_balls(self, q) -> list[list]:
        """Each leg's nominal posture over the ball of poses ``q`` (k, 6): three balls of
        (k,) per leg, with their derivatives by ``q``'s seeds when it has them (the
        module's Krawczyk test and eq. 4); unbounded where the test fails."""
        postures, failed = self._postures_over(q)
        if failed.any():
            postures = [[_unbounded(b, failed) for b in leg] for leg in postures]
        return postures

    def _postures_over(self, q) -> tuple[list[list], NDArray]:
        """:meth:`posture_balls` with the rows where a leg's test failed (k,) apart: there
        the balls are the centre's posture (radius 0), so that no ∞ enters the arithmetic;
        the results of those rows are made unbounded after it (:func:`_unbounded`)."""
        from ..certification.balls import Ball

        qm, qr = q.m, np.broadcast_to(q.r, q.m.shape)
        th_c = self.postures(qm)
        boxed, centred = Ball.seeded(qm, qr, 0, 6), Ball.seeded(qm, np.zeros_like(qm), 0, 6)
        R_box, R_c = _rpy(boxed), _rpy(centred)
        out, failed = [], np.zeros(len(qm), bool)
        for i, leg in enumerate(self.legs):
            a = list(leg.attach)
            T = np.stack([boxed[:, r] + e for r, e in enumerate(_rotate(R_box, a))], axis=1)
            Tc = np.stack([centred[:, r] + e for r, e in enumerate(_rotate(R_c, a))], axis=1)
            K, D, ok = self._posture(leg, th_c[:, i], (T, Tc), (boxed, qr))
            failed |= ~ok
            out.append(_seeded(K, D, q))
        return out, failed

    def _posture(self, leg, th, T: tuple, q: tuple) -> tuple:
        """The Krawczyk test of one leg's posture over the box, on its deviation ``u`` from
        the linear motion ``θ_c + D_c (q − c)`` (``D_c = ∂θ/∂q`` at the centre: ``u`` is
        second order in the box's size, so the test holds on boxes where one on ``θ`` itself,
        of first-order width, fails): ``K`` as ``(mid, rad)`` (k, 3), ``∂θ/∂q`` over it as
        ``(mid, rad)`` (k, 3, 6), and whether the test held."""
        from ..certification.balls import Ball
        from ..certification.closed import _inverse, _solved

        (T, Tc), (boxed, qr) = T, q
        if not len(th):
            return (th, th), (np.zeros((0, 3, 6)), np.zeros((0, 3, 6))), np.ones(0, bool)
        Jc = leg.chain.kinematic_jacobian(th)
        Y = _inverse(Jc)  # NaN rows: a singular leg fails
        absY = np.abs(Y)
        Dc = np.where(np.isfinite(Y), Y, 0.0) @ Tc.dm  # (k, 3, 6)
        dq = boxed - boxed.m  # Q − c, seeded
        lin = [th[:, j] + sum(dq[:, s] * Dc[:, j, s] for s in range(6)) for j in range(JOINTS)]
        F0 = chain_tip(leg.chain, [Ball(th[:, j], 0.0) for j in range(JOINTS)], leg.chain.values)
        Fl = chain_tip(leg.chain, lin, leg.chain.values)
        res0 = np.stack([F0[r] - Tc[:, r] for r in range(3)], axis=1)
        slope = np.stack([Fl[r] - T[:, r] for r in range(3)], axis=1)  # ∂res/∂q over Q
        step = -np.einsum("kij,kj->ki", Y, res0.m)
        spread = (absY @ res0.r[..., None])[..., 0] + np.einsum(
            "kis,ks->ki", np.abs(Y @ slope.dm) + absY @ slope.dr, qr)
        spread = spread * (1 + 1e-12) + 3 * 2.0**-52 * (absY @ np.abs(res0.m)[..., None])[..., 0]
        wide = np.einsum("kjs,ks->kj", np.abs(Dc), qr) * (1 + 1e-12)  # θ_lin's reach
        rho = 1.5 * (np.abs(step) + spread) + 1e-15 * (1 + np.abs(th))
        near = np.abs(np.eye(3) - Y @ Jc) + 8 * 2.0**-52 * (absY @ np.abs(Jc))
        ok = np.zeros(len(th), bool)
        for _ in range(_TRIES):
            J = self._jacobian(leg, th, np.minimum(wide + rho, np.pi))
            Krad = spread + (_contraction(J, Y, near, wide + rho) @ rho[..., None])[..., 0]
            Krad = Krad * (1 + 1e-12) + 2.0**-50 * np.abs(th + step)
            reach = np.abs(step) + Krad
            ok = np.all(reach < rho, axis=1) & np.all(np.isfinite(reach), axis=1)
            if ok.all():
                break
            grown = np.minimum(1.5 * np.where(np.isfinite(reach), reach, rho), np.pi)
            rho = np.where(ok[:, None], rho, grown)  # an angle's ball wider than π is no use
        Krad = np.minimum(wide + np.abs(step) + Krad, np.pi)  # θ over Q: θ_lin(Q) + K_u
        Jm, Jr, dJm, dJr = self._jacobian(leg, th, Krad)  # over K
        P0 = np.concatenate([Jc, -T.dm], axis=2)  # [A | G] at the centre, mean-value form
        P0r = np.concatenate([8 * 2.0**-52 * np.abs(Jc), T.dr], axis=2)
        dP = [np.concatenate([d, np.zeros((len(th), 3, 6, 3))], axis=2) for d in (dJm, dJr)]
        sok, Dm, Dr, _ = _solved(Jm, Jr, -T.dm, T.dr, (P0, P0r, *dP, Krad))
        good = ok & sok
        keep = good[:, None]
        K = th, np.where(keep, Krad, 0.0)
        D = np.where(keep[..., None], Dm, 0.0), np.where(keep[..., None], Dr, 0.0)
        return K, D, good

    @staticmethod
    def _jacobian(leg, th, rho) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """The leg's joints' Jacobian over ``th ± rho`` (k, 3) as ``(mid, rad)`` and its
        derivatives by the joints there (k, 3, 3, 3), by the balls' forward mode."""
        from ..certification.balls import Ball

        seeded = Ball.seeded(th, rho, 0, JOINTS)
        sweep = chain_sweep(leg.chain, [seeded[:, j] for j in range(JOINTS)], leg.chain.values)
        cols = [chain_columns(leg.chain, sweep, [k for k, t in enumerate(leg.chain.transforms)
                                                 if t.joint == j], geared=True)
                for j in range(JOINTS)]  # fmt: skip
        J = assembled({(r, j): cols[j][r] for r in range(3) for j in range(JOINTS)},
                      (len(th), 3, JOINTS))  # fmt: skip
        return J.m, J.r, J.dm, J.dr

    def _leg_state(self, i: int, X, pose: tuple, y) -> tuple:
        """Leg ``i``'s joints (nominal posture plus the passive joints' motions), its
        chain's values and its platform joint, entry by entry."""
        leg, th0 = self.legs[i], pose[2][i]
        th = list(th0)
        for m, j in enumerate(j for j in range(JOINTS) if j != leg.actuated):
            th[j] = th0[j] + X[:, 6 + 2 * i + m]
        values, a = dict(leg.chain.values), list(leg.attach)
        for n, pos in self._leg_variables(i).items():
            if n.startswith("platform."):
                a["xyz".index(n[-1])] = y[pos]
            else:
                values[n] = y[pos]
        return th, values, a

    def _leg_rows(self, i: int, X, pose: tuple, y) -> list:
        """Leg ``i``'s three loop equations, entry by entry (``pose``: the poses, their
        ``R₀`` and the legs' posture balls), less the nominal identity ``F_i(θ⁰, y₀) = t₀ +
        R₀ (a⁰ − c)`` (exact at the true posture, which the posture's ball contains):
        ``ΔF_i − (X_t + (R(g) − I) R₀ (a − c) + R₀ δa)``, every term carrying a deviation
        (:func:`~mechtol.kinematics.elementwise.chain_deviation`), as the hexapod's closure
        is written."""
        leg, (_, R0, postures) = self.legs[i], pose
        dth: list = [0.0] * JOINTS
        for m, j in enumerate(j for j in range(JOINTS) if j != leg.actuated):
            dth[j] = X[:, 6 + 2 * i + m]
        changed, da = {}, [0.0, 0.0, 0.0]
        for n, pos in self._leg_variables(i).items():
            if n.startswith("platform."):
                r = "xyz".index(n[-1])
                da[r] = y[pos] - leg.attach[r]
            else:
                changed[n] = y[pos] - leg.chain.values[n]
        dtip = chain_deviation(leg.chain, postures[i], dth, changed)
        c = [float(v) for v in self.tool]
        w = _rotate(R0, [leg.attach[r] - c[r] + da[r] for r in range(3)])
        g = [X[:, 3 + r] * (0.5 / self.turn) for r in range(3)]
        s = g[0] * g[0] + g[1] * g[1] + g[2] * g[2]
        gw = g[0] * w[0] + g[1] * w[1] + g[2] * w[2]
        cross = [g[1] * w[2] - g[2] * w[1], g[2] * w[0] - g[0] * w[2], g[0] * w[1] - g[1] * w[0]]
        moved = [(-2.0 * s * w[r] + 2.0 * g[r] * gw + 2.0 * cross[r]) / (1 + s) for r in range(3)]
        Rda = _rotate(R0, da)
        return [dtip[r] - (X[:, r] + moved[r] + Rda[r]) for r in range(3)]

    def _leg_variables(self, i: int) -> dict[str, int]:
        """Leg ``i``'s dimensions that are design variables, by name (its chain's parameter,
        or ``platform.x|y|z`` for its platform joint), and their positions in ``y``."""
        off, leg = self._offset(i), self.legs[i]
        out = {n: self._at[off + j] for j, n in enumerate(leg.chain.parameter_names)
               if self._at[off + j] >= 0}  # fmt: skip
        base = len(self._nominal) - 3 * LEGS + 3 * i
        out.update({f"platform.{ax}": self._at[base + r] for r, ax in enumerate("xyz")
                    if self._at[base + r] >= 0})  # fmt: skip
        return out

    def partials(self, X, q, y):
        """``[∂g/∂X | ∂g/∂y]`` (k, 18, 18 + ny), entry by entry on balls (the chains'
        columns ``u × (E − o)``, the Cayley map's derivative), with the derivatives the
        balls' seeds carry."""
        if isinstance(X, np.ndarray) and isinstance(q, np.ndarray):
            gX, _, gy = self.jacobians(X, q, y)
            return np.concatenate([gX, gy], axis=2)
        postures, failed = self._postures_over(q)
        pose, entries = (q, _rpy(q), postures), {}
        for i in range(LEGS):
            self._leg_partials(i, (X, y), pose, entries)
        return _unbounded(assembled(entries, (len(X), 3 * LEGS, X.shape[1] + len(y))), failed)

    def _leg_partials(self, i: int, Xy: tuple, pose: tuple, out: dict) -> None:
        """Leg ``i``'s nonzero partials into ``out`` by (row, column) of ``[X | y]``."""
        (X, y), R0, leg = Xy, pose[1], self.legs[i]
        nX, rows = X.shape[1], range(3 * i, 3 * i + 3)
        th, values, a = self._leg_state(i, X, pose, y)
        sweep = chain_sweep(leg.chain, th, values)
        passive = [j for j in range(JOINTS) if j != leg.actuated]
        for m, j in enumerate(passive):
            moves = [k for k, t in enumerate(leg.chain.transforms) if t.joint == j]
            d = chain_columns(leg.chain, sweep, moves, geared=True)
            for r in range(3):
                out[rows[r], 6 + 2 * i + m] = d[r]
        for r in range(3):
            out[rows[r], r] = -1.0
        g = [X[:, 3 + r] * (0.5 / self.turn) for r in range(3)]
        c = [float(v) for v in self.tool]
        w = _rotate(R0, [a[r] - c[r] for r in range(3)])
        for j, col in enumerate(_cayley_partials(g, w)):
            for r in range(3):
                out[rows[r], 3 + j] = -(0.5 / self.turn) * col[r]
        for n, pos in self._leg_variables(i).items():
            if n.startswith("platform."):
                e = "xyz".index(n[-1])
                d = [-v for v in _turned(g, [R0[0][e], R0[1][e], R0[2][e]])]
            else:
                picked = [k for k, t in enumerate(leg.chain.transforms) if t.parameter == n]
                d = chain_columns(leg.chain, sweep, picked)
            for r in range(3):
                out[rows[r], nX + pos] = d[r]


def _contraction(J: tuple, Y: NDArray, near: NDArray, rho: NDArray) -> NDArray:
    """``|I − Y ∂F/∂θ|`` over ``[Θ]``: the smaller of the natural enclosure and the
    mean-value form ``|I − Y J_c| + Σ_j (|Y ∂_j J_m| + |Y| ∂_j J_r) ρ_j`` (second order in
    ``ρ``: the Jacobian's own variation, not its enclosure's wrapping)."""
    Jm, Jr, dJm, dJr = J
    absY = np.abs(Y)
    natural = np.abs(np.eye(3) - Y @ Jm) + absY @ Jr
    spread = (np.abs(np.einsum("kij,kjls->kils", Y, dJm)) +
              np.einsum("kij,kjls->kils", absY, dJr))
    centred = near + np.einsum("kils,ks->kil", spread, rho) * (1 + 1e-12)
    return np.minimum(natural, centred)


def _unbounded(b, failed: NDArray):
    """The ball ``b`` with its rows ``failed`` (first axis) of radius ∞ (and derivatives)."""
    from ..certification.balls import Ball

    if not failed.any():
        return b
    shape = (-1,) + (1,) * (b.m.ndim - 1)
    r = np.where(failed.reshape(shape), np.inf, b.r)
    if b.dm is None:
        return Ball(b.m, r)
    return Ball(b.m, r, b.dm, np.where(failed.reshape((*shape, 1)), np.inf, b.dr))


def _seeded(K: tuple, D: tuple, q) -> list:
    """The posture ``K`` (mid, rad) as three balls, with the derivatives ``D ∂q/∂seeds``
    when ``q`` is seeded."""
    from ..certification.balls import Ball

    (Km, Kr), (Dm, Dr) = K, D
    if q.dm is None:
        return [Ball(Km[:, j], Kr[:, j]) for j in range(JOINTS)]
    qd, qdr = q.dm, np.broadcast_to(q.dr, q.dm.shape)
    dm = np.einsum("kjs,ksn->kjn", Dm, qd)
    dr = np.einsum("kjs,ksn->kjn", Dr, np.abs(qd) + qdr) + np.einsum(
        "kjs,ksn->kjn", np.abs(Dm), qdr)
    dr = dr * (1 + 1e-12) + 6 * 2.0**-52 * np.abs(dm)
    return [Ball(Km[:, j], Kr[:, j], dm[:, j], dr[:, j]) for j in range(JOINTS)]


def _cayley_partials(g: list, w: list) -> list:
    """``∂(R(g) w)/∂g_j`` for j = 0, 1, 2 (three entries each): the quotient rule on
    ``((1 − gᵀg) w + 2 g (gᵀw) + 2 g × w) / (1 + gᵀg)``."""
    f = _turned(g, w)
    den = 1 + (g[0] * g[0] + g[1] * g[1] + g[2] * g[2])
    gw = g[0] * w[0] + g[1] * w[1] + g[2] * w[2]
    ex = [[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]]  # e_j × w
    return [[(-2 * g[j] * w[r] + (2 * gw if r == j else 0.0) + 2 * g[r] * w[j] + 2 * ex[j][r]
              - 2 * g[j] * f[r]) / den for r in range(3)] for j in range(3)]  # fmt: skip


def assembled(entries: dict, shape: tuple):
    """The ball of ``shape`` (k, rows, cols) whose entries at ``(row, col)`` are
    ``entries``' (floats, or balls of (k,)), zero elsewhere."""
    from ..certification.balls import Ball, _lift

    balls = {key: _lift(e) for key, e in entries.items()}
    n = next((b.dm.shape[-1] for b in balls.values() if b.dm is not None), None)
    m, r = np.zeros(shape), np.zeros(shape)
    dm, dr = (None, None) if n is None else (np.zeros((*shape, n)), np.zeros((*shape, n)))
    for (row, col), b in balls.items():
        m[:, row, col], r[:, row, col] = b.m, b.r
        if n is not None and b.dm is not None:
            dm[:, row, col], dr[:, row, col] = b.dm, b.dr
    return Ball(m, r, dm, dr)


def enclosed(mech: LoopMechanism) -> LoopMechanism:
    """The platform on legs ``mech`` with a closure ``certify`` encloses over boxes of poses
    (and its partials on enclosures): the same model on arrays."""
    closure = mech.closure
    if not isinstance(closure, LegsClosure) or isinstance(closure, EnclosedLegsClosure):
        return mech
    new = EnclosedLegsClosure(closure.legs, closure.tool, closure.home, closure.chosen,
                              closure.turn)  # fmt: skip
    object.__setattr__(new, "_cache", closure._cache)  # the postures solved so far: the same
    return replace(mech, closure=new, closure_jacobians=new.jacobians,
                   closure_jacobian_X=new.wrt_X, closure_partials=new.partials)
