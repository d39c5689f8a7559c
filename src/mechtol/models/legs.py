"""A platform on six legs, each a serial chain from the base to a spherical joint on the
platform: a :class:`~mechtol.LoopMechanism` whose poses are the platform's nominal poses.

Leg ``i`` is a :class:`~mechtol.Chain` (DH, modified DH or URDF joints, its base frame placing
it in the robot's base frame) with three joints, one actuated, whose tip is the centre of the
spherical joint holding the platform point ``a_i`` (platform frame): a 6-UPS, 6-RUS or 6-PUS
platform, written leg by leg.  The chains' parameters are the dimensions (``leg{i}.<name>``:
``leg1.base.x``, ``leg1.theta1``, ``leg1.d3`` …; the actuated joint's offset is the actuator's
zero), with the platform joints ``platform{i}.x|y|z``.

At a nominal platform pose ``q = (x, y, z, roll, pitch, yaw)`` (``R₀ = Rz Ry Rx``) each leg
takes the posture that reaches ``p + R₀ a_i`` (its inverse kinematics, followed by
continuation from the ``home`` pose in the assembly mode of the legs' ``joints``); the
actuators are held there.  The forward model solves the 18 closure equations

    g_i = F_i(θ_i⁰(q) + δθ_i, y) − (t₀ + X_t + R(ω̃) R₀ (a_i − c)) = 0

for the tool point's error ``X_t``, the platform's small rotation ``L ω̃`` (Cayley, as the
hexapod's) and the passive joints' motions ``δθ_i`` (two per leg), by Newton's method; ``X = 0``
at the nominal dimensions.

Examples
--------
>>> import numpy as np
>>> from mechtol.models.hexapod import hexagon
>>> from mechtol.models.legs import legged_platform, ups_leg
>>> b, a = hexagon(0.5, 20), hexagon(0.3, 10)
>>> legs = [ups_leg(b[i], a[i], a[i] + [0, 0, 0.8]) for i in range(6)]
>>> mech = legged_platform(legs, [[0, 0, 0.8, 0, 0, 0]])
>>> len(mech.variables), float(np.abs(mech.forward()).max()) < 1e-15
(126, True)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..kinematics.chains import Chain, DHRow, Origin
from ..kinematics.closedloop import LoopMechanism, _fd_batched
from ..model import Output, Poses, Variable
from ._dims import chosen, positions
from .hexapod import POSE_COORDINATES, platform_inputs, rpy_matrices

__all__ = ["Leg", "LegError", "LegsClosure", "leg_postures", "legged_platform", "ups_leg"]

LEGS, JOINTS = 6, 3
_STEPS = 10  # continuation steps from the home pose to each pose, at least
_STEP_LENGTH, _STEP_TURN = 0.01, 0.02  # per step at most: m (× the size), rad
_JUMP = 0.25  # a joint that moves more in one step has jumped (rad; × the size for a length)


class LegError(InputError):
    """A leg refused: ``leg`` (0-based), and whether at the home pose (its table is at
    fault) or at a pose (``pose``, 0-based)."""

    def __init__(self, text: str, leg: int, pose: int | None = None) -> None:
        super().__init__(text)
        self.leg, self.pose = leg, pose


@dataclass(frozen=True)
class Leg:
    """One leg: ``chain`` (its tip the platform joint's centre, base frame of the robot),
    the platform joint ``attach`` (platform frame, m), the ``actuated`` joint (0-based) and
    the posture ``joints`` (rad or m) the home pose's inverse kinematics starts from: the
    leg's assembly mode."""

    chain: Chain
    attach: tuple[float, float, float]
    actuated: int
    joints: tuple[float, ...] | None = None


def ups_leg(base: ArrayLike, attach: ArrayLike, target: ArrayLike) -> Leg:
    """A UPS leg from ``base`` (m, base frame) to the platform joint ``attach`` (platform
    frame): a universal joint (two revolute joints, standard DH, α = 90°) and the actuated
    prismatic joint along the leg, its posture guess pointing at ``target`` (where the
    platform joint is at the home pose, base frame)."""
    b, t = np.asarray(base, float), np.asarray(target, float)
    v = t - b
    rows = [DHRow(0.0, 0.0, 0.0, np.pi / 2, joint="revolute"),
            DHRow(0.0, 0.0, 0.0, np.pi / 2, joint="revolute"),
            DHRow(0.0, 0.0, 0.0, 0.0, joint="prismatic")]  # fmt: skip
    chain = Chain.from_dh(rows, base=Origin(tuple(b), (0.0, 0.0, 0.0)), name="UPS leg")
    # its tip is d3 (cos θ1 sin θ2, sin θ1 sin θ2, −cos θ2): the posture that points at t
    th1 = float(np.arctan2(v[1], v[0]))
    th2 = float(np.arccos(-v[2] / np.linalg.norm(v)))
    a = tuple(float(v) for v in np.asarray(attach, float))
    return Leg(chain, a, 2, (th1, th2, float(np.linalg.norm(v))))


def _turned(g, w):
    """``R(g) w`` (Cayley) of a list of three arrays ``g`` and ``w`` (k, 3): real or complex."""
    s = g[0] * g[0] + g[1] * g[1] + g[2] * g[2]
    gw = g[0] * w[:, 0] + g[1] * w[:, 1] + g[2] * w[:, 2]
    cross = [g[1] * w[:, 2] - g[2] * w[:, 1], g[2] * w[:, 0] - g[0] * w[:, 2],
             g[0] * w[:, 1] - g[1] * w[:, 0]]  # fmt: skip
    return np.stack([((1 - s) * w[:, r] + 2 * g[r] * gw + 2 * cross[r]) / (1 + s)
                     for r in range(3)], axis=1)  # fmt: skip


def _size(legs: tuple[Leg, ...]) -> float:
    lengths = [abs(v) for leg in legs for n, v in leg.chain.values.items()
               if not leg.chain.is_angle(n)]  # fmt: skip
    return max([1.0, *lengths])


def _newton(leg: Leg, P: NDArray, theta: NDArray, size: float, iters: int = 30):
    """Joint values of ``leg`` reaching the points ``P`` (k, 3) from ``theta`` (k, 3), and
    whether each converged: damped least squares (Levenberg-Marquardt, each row its own
    damping), so that a start at a singular posture (a universal joint's gimbal) still
    moves, and Newton's steps near the solution."""
    r = leg.chain.forward(theta) - P
    cost = np.sum(r * r, axis=1)
    lam = np.full(len(P), 1e-6)
    eye = np.eye(JOINTS)
    floor = (1e-15 * size) ** 2  # to rounding: the postures are the nominal model
    for _ in range(iters):
        if np.all(cost <= floor):
            break
        J = leg.chain.kinematic_jacobian(theta)
        A = np.swapaxes(J, 1, 2) @ J
        grad = np.einsum("kij,ki->kj", J, r)
        step = -np.linalg.solve(A + lam[:, None, None] * (eye * size**2), grad[..., None])[..., 0]
        trial = theta + step
        r_new = leg.chain.forward(trial) - P
        c_new = np.sum(r_new * r_new, axis=1)
        better = c_new < cost
        theta = np.where(better[:, None], trial, theta)
        r = np.where(better[:, None], r_new, r)
        cost = np.where(better, c_new, cost)
        lam = np.where(better, np.maximum(lam / 10, 1e-15), lam * 10)
    return theta, np.sqrt(cost) <= 1e-11 * size


def _targets(legs: tuple[Leg, ...], Q: NDArray) -> NDArray:
    """Where each leg's tip must be at the nominal poses ``Q``: ``p + R₀ a_i`` (k, 6, 3)."""
    R0 = rpy_matrices(Q)
    A = np.array([leg.attach for leg in legs])
    return Q[:, None, :3] + np.einsum("kij,lj->kli", R0, A)


def _follow(leg: Leg, i: int, legs, path, start: NDArray, size: float):
    """Leg ``i``'s postures along the straight paths from ``home`` to the poses ``Q``
    (``path = (home, Q)``), from its home posture ``start``: a step that moves a joint by
    more than :data:`_JUMP` is taken again in quarters (down to 1/64 of a step), so that a
    posture follows its own branch near a universal joint's gimbal; a pose whose step still
    jumps there, or does not converge, is marked failed."""
    h, Q = path
    d = Q - h
    n = int(max(_STEPS, np.ceil(np.abs(d[:, :3]).max() / (_STEP_LENGTH * size)),
                np.ceil(np.abs(d[:, 3:]).max() / _STEP_TURN)))  # fmt: skip
    jump = np.array([_JUMP if t == "revolute" else _JUMP * size for t in leg.chain.joint_types])
    th = np.repeat(start, len(Q), axis=0)
    ok = np.ones(len(Q), bool)
    at, step = 0.0, 1.0 / n
    while at < 1.0 - 1e-12:
        to = min(at + step, 1.0)
        new, converged = _newton(leg, _targets(legs, h + d * to)[:, i], th, size)
        calm = np.all(np.abs(new - th) <= jump, axis=1)
        if not calm.all() and step > 1.0 / (64 * n):
            step /= 4
            continue
        ok &= converged & calm
        th, at, step = new, to, min(2 * step, 1.0 / n)
    return th, ok


def leg_postures(legs: tuple[Leg, ...], Q: ArrayLike, home: ArrayLike) -> NDArray[np.float64]:
    """The legs' nominal postures at the platform poses ``Q`` (k, 6): (k, 6, 3), by the
    inverse kinematics at ``home`` from each leg's ``joints``, then continuation along the
    straight path from ``home`` to each pose (the assembly mode of ``joints`` is kept).

    Raises
    ------
    InputError
        A leg that cannot reach a pose (out of reach, or a singular leg on the way).
    """
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    h = np.asarray(home, dtype=float)
    size = _size(legs)
    theta = np.empty((len(Q), LEGS, JOINTS))
    T_home = _targets(legs, h[None])[0]
    for i, leg in enumerate(legs):
        start = np.zeros(JOINTS) if leg.joints is None else np.asarray(leg.joints, float)
        th, ok = _newton(leg, T_home[i][None], start[None], size, iters=200)
        if not ok.all():
            raise LegError(f"leg {i + 1} does not reach its platform joint at the home pose "
                           "from its joints (a posture near it starts the inverse kinematics)",
                           i)  # fmt: skip
        th_i, ok = _follow(leg, i, legs, (h, Q), th, size)
        if not ok.all():
            k = int(np.flatnonzero(~ok)[0])
            raise LegError(f"leg {i + 1} cannot reach its platform joint at pose {k + 1} "
                           "from the home pose: out of reach, or a singular leg or a change "
                           "of its assembly mode on the straight path from home", i, k)  # fmt: skip
        theta[:, i] = th_i
    return theta


@dataclass(frozen=True, eq=False)
class LegsClosure:
    """``g(X, q, y)`` of a legged platform and its partials (picklable).

    ``X = (X_t, L ω̃, δθ)``: the tool point's error, the platform's small rotation (``L`` =
    :attr:`turn`) and the passive joints' motions, two per leg; ``q`` the nominal platform
    poses; ``y`` the design variables (:attr:`chosen` of :attr:`names`), or columns of them
    (ny, k).  The legs' nominal postures at the poses are solved once per pose and kept."""

    legs: tuple[Leg, ...]
    tool: NDArray[np.float64]
    home: NDArray[np.float64]
    chosen: tuple[int, ...]
    turn: float = 1.0
    encloses = False  # postures solved on arrays: certify takes legs_enclosed's form
    names: tuple[str, ...] = field(init=False)
    _nominal: NDArray = field(init=False, repr=False)
    _at: tuple[int, ...] = field(init=False, repr=False)
    _cache: dict = field(init=False, repr=False, default_factory=dict)

    def __post_init__(self) -> None:
        names, values = [], []
        for i, leg in enumerate(self.legs, start=1):
            names += [f"leg{i}.{n}" for n in leg.chain.parameter_names]
            values += [leg.chain.values[n] for n in leg.chain.parameter_names]
        for i, leg in enumerate(self.legs, start=1):
            names += [f"platform{i}.{ax}" for ax in "xyz"]
            values += list(leg.attach)
        object.__setattr__(self, "names", tuple(names))
        object.__setattr__(self, "_nominal", np.array(values, dtype=float))
        object.__setattr__(self, "_at", positions(len(names), self.chosen))

    def _offset(self, i: int) -> int:
        return sum(len(leg.chain.parameter_names) for leg in self.legs[:i])

    def postures(self, q: NDArray) -> NDArray:
        """The legs' nominal postures at the rows of ``q`` (k, 6, 3), solved once per row
        (Newton's iterations ask for the same rows again and again: the last answer is kept
        as it is)."""
        q = np.ascontiguousarray(q, dtype=float)
        if not len(q):
            return np.empty((0, LEGS, JOINTS))
        last = self._cache.get("last")
        if last is not None and last[0].shape == q.shape and np.array_equal(last[0], q):
            return last[1]
        keys = [row.tobytes() for row in q]
        if len(self._cache) > 200_000:  # a bound on what repeated sub-batches keep
            self._cache.clear()
        fresh = [key for key in dict.fromkeys(keys) if key not in self._cache]
        if fresh:
            rows = np.array([np.frombuffer(key) for key in fresh])
            for key, th in zip(fresh, leg_postures(self.legs, rows, self.home)):
                self._cache[key] = th
        out = np.stack([self._cache[key] for key in keys])
        out.flags.writeable = False
        self._cache["last"] = (q.copy(), out)
        return out

    def _parts(self, y, i: int):
        """Leg ``i``'s chain parameters that are design variables (``{name: value}``) and its
        platform joint (3,) or (k, 3)."""
        off, leg = self._offset(i), self.legs[i]
        over = {}
        for j, n in enumerate(leg.chain.parameter_names):
            pos = self._at[off + j]
            if pos >= 0:
                over[n] = y[pos]
        base = len(self._nominal) - 3 * LEGS + 3 * i
        a = [y[self._at[base + r]] if self._at[base + r] >= 0 else self._nominal[base + r]
             for r in range(3)]  # fmt: skip
        return over, np.stack(np.broadcast_arrays(*a), axis=-1)

    def _nominal_postures(self, X, q) -> NDArray:
        """The legs' nominal postures at ``q`` (k, 6, 3): solved per pose here; unknowns of
        ``X`` in the closure that certify encloses (:mod:`.legs_enclosed`)."""
        return self.postures(q)

    def _state(self, X, q, y, i: int):
        leg = self.legs[i]
        theta = self._nominal_postures(X, q)[:, i].copy()
        passive = [j for j in range(JOINTS) if j != leg.actuated]
        theta[:, passive] += X[:, 6 + 2 * i : 8 + 2 * i]
        over, a = self._parts(y, i)
        w = np.einsum("kij,kj->ki", rpy_matrices(q), np.broadcast_to(a - self.tool, (len(q), 3)))
        return theta, over, w, passive

    def __call__(self, X, q, y):
        g = [X[:, 3 + r] * (0.5 / self.turn) for r in range(3)]
        t0 = q[:, :3] + np.einsum("kij,j->ki", rpy_matrices(q), self.tool)
        rows = []
        for i, leg in enumerate(self.legs):
            theta, over, w, _ = self._state(X, q, y, i)
            tip = leg.chain.forward(theta, over)
            rows.append(tip - (t0 + X[:, :3] + _turned(g, w)))
        return np.concatenate(rows, axis=1)

    def _g_rot(self, X, w):
        """``−∂(R(g) w)/∂(L ω̃)`` (k, 3, 3) by complex steps (the Cayley map is analytic)."""
        h = 1e-30
        cols = []
        for j in range(3):
            g = [X[:, 3 + r] * (0.5 / self.turn) + (1j * h * 0.5 / self.turn if r == j else 0)
                 for r in range(3)]  # fmt: skip
            cols.append(-_turned(g, w.astype(complex)).imag / h)
        return np.stack(cols, axis=2)

    def wrt_X(self, X: NDArray, q: NDArray, y: NDArray) -> NDArray:
        """``∂g/∂X`` (k, 18, 18): Newton's step needs no other partial."""
        k, n = len(X), X.shape[1]
        out = np.zeros((k, 3 * LEGS, n))
        for i, leg in enumerate(self.legs):
            theta, over, w, passive = self._state(X, q, y, i)
            rows = slice(3 * i, 3 * i + 3)
            out[:, rows, :3] = -np.eye(3)
            out[:, rows, 3:6] = self._g_rot(X, w)
            out[:, rows, 6 + 2 * i : 8 + 2 * i] = leg.chain.kinematic_jacobian(theta, over)[
                :, :, passive]  # fmt: skip
        return out

    def jacobians(self, X: NDArray, q: NDArray, y: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        """``(∂g/∂X, ∂g/∂q, ∂g/∂y)``: analytic in ``X`` and ``y`` (the chains' Jacobians),
        ``∂g/∂q`` (singularity measures only) by central differences."""
        gX = self.wrt_X(X, q, y)
        ny = y.shape[0]
        gy = np.zeros((len(X), 3 * LEGS, ny))
        g = [X[:, 3 + r] * (0.5 / self.turn) for r in range(3)]
        R0 = rpy_matrices(q)
        for i, leg in enumerate(self.legs):
            theta, over, _, _ = self._state(X, q, y, i)
            rows = slice(3 * i, 3 * i + 3)
            off = self._offset(i)
            names = leg.chain.parameter_names
            mine = [(j, self._at[off + j]) for j in range(len(names)) if self._at[off + j] >= 0]
            if mine:
                J = leg.chain.parameter_jacobian(theta, [names[j] for j, _ in mine], over)
                for c, (_, pos) in enumerate(mine):
                    gy[:, rows, pos] = J[:, :, c]
            base = len(self._nominal) - 3 * LEGS + 3 * i
            for r in range(3):
                pos = self._at[base + r]
                if pos >= 0:  # −R(g) R₀ e_r: the platform joint moves the point it holds
                    gy[:, rows, pos] = -_turned(g, R0[:, :, r])
        reps = 2 * q.shape[1]
        yy = np.tile(y, (1, reps)) if y.ndim == 2 else y
        gq = _fd_batched(lambda Z, Xt: self(Xt, Z, yy), q, X)
        return gX, gq, gy


SINGULAR_LEG = 1e8  # a leg whose joints' Jacobian is worse conditioned is refused


def _regular(legs: tuple[Leg, ...], theta: NDArray) -> None:
    """Refuse a leg at (or near) a singular posture of its own at a pose: its three joints'
    Jacobian (a universal joint's gimbal, a crank along its rod) not of full rank."""
    for i, leg in enumerate(legs):
        with np.errstate(divide="ignore"):
            cond = np.linalg.cond(leg.chain.kinematic_jacobian(theta[:, i]))
        bad = np.flatnonzero(~(cond <= SINGULAR_LEG))
        if bad.size:
            k = int(bad[0])
            raise LegError(f"leg {i + 1} is at a singular posture at pose {k + 1}: its "
                           f"joints' Jacobian has cond {cond[k]:.3g} (above {SINGULAR_LEG:g}): "
                           "the leg cannot hold the platform there", i, k)


def legged_platform(
    legs: list[Leg] | tuple[Leg, ...],
    poses: ArrayLike,
    *,
    tool: ArrayLike = (0.0, 0.0, 0.0),
    home: ArrayLike | None = None,
    orientation_scale: float | None = None,
    name: str = "legged platform",
    vary: tuple[str, ...] | None = None,
) -> LoopMechanism:
    """A platform on six three-joint legs at the nominal platform poses ``poses`` (k, 6).

    Parameters
    ----------
    legs : sequence of Leg
        Six legs, each a chain with three joints (one actuated) from the base to the centre
        of its platform joint.
    poses : array_like, shape (k, 6), or Poses
        Nominal platform poses ``(x, y, z)`` in m, ``(roll, pitch, yaw)`` in rad.
    tool : array_like, shape (3,)
        The tool point in the platform frame (m): the performance.
    home : array_like, shape (6,), optional
        The pose whose inverse kinematics starts from the legs' ``joints`` (the first pose
        by default); every pose is reached from it by continuation.
    orientation_scale : float, optional
        Also make the platform's small rotation a performance (rows ``L ω̃``).
    name : str
        Shown in results.
    vary : tuple of str, optional
        The dimensions that are design variables (all by default).

    Returns
    -------
    LoopMechanism
        Variables ``leg{i}.<chain parameter>`` and ``platform{i}.x|y|z``; outputs the tool
        point's error ``Ex, Ey, Ez`` (then the rotation rows).
    """
    legs = tuple(legs)
    if len(legs) != LEGS:
        raise InputError(f"{name}: a platform on legs has {LEGS} legs (one actuated joint "
                         f"each, six degrees of freedom); got {len(legs)}")  # fmt: skip
    for i, leg in enumerate(legs, start=1):
        if leg.chain.dof != JOINTS or not 0 <= leg.actuated < JOINTS:
            raise InputError(f"{name}: leg {i} has {leg.chain.dof} joints and actuated joint "
                             f"{leg.actuated + 1}; a leg has {JOINTS} joints (one actuated, "
                             "two passive) ending at the centre of its spherical platform "
                             "joint")  # fmt: skip
    Q, labels, c, h = platform_inputs(poses, tool, home)
    turn = 1.0 if orientation_scale is None else float(orientation_scale)
    probe = LegsClosure(legs, c, h, (), turn)
    picked = chosen(probe.names, vary, "legged platform")
    closure = LegsClosure(legs, c, h, picked, turn)
    _regular(legs, closure.postures(Q))  # every leg reaches every pose, not at a singularity
    variables = []
    for j in picked:
        n = closure.names[j]
        leg_no, _, param = n.partition(".")
        angle = leg_no.startswith("leg") and legs[int(leg_no[3:]) - 1].chain.is_angle(param)
        variables.append(Variable(n, float(closure._nominal[j]), "rad" if angle else "m"))
    outputs = [Output(f"E{ax}", "m") for ax in "xyz"]
    if orientation_scale is not None:
        unit = "rad" if turn == 1.0 else "m"
        outputs += [Output(f"{'ω' if turn == 1.0 else 'Lω'}{ax}", unit) for ax in "xyz"]
    return LoopMechanism(
        name=name, variables=tuple(variables), outputs=tuple(outputs),
        poses=Poses(Q, labels, POSE_COORDINATES), closure=closure,
        assembly=np.zeros((len(Q), 6 + 2 * LEGS)), closure_jacobians=closure.jacobians,
        closure_jacobian_X=closure.wrt_X, vector_y=True, residual_power=1,
        rows=(0, 1, 2, 3, 4, 5) if orientation_scale is not None else (0, 1, 2),
    )  # fmt: skip
