"""PAR2 planar parallel manipulator (Brahmia et al. 2022, secs 2 and 4), a LoopMechanism.

Geometry from eqs 15-16: motors at ``P1 = (D1, 0)`` and ``P2 = (-D2, 0)``; arm ``i`` of
length ``La_i`` at angle ``q_i``; forearm ``Lb_i`` to ``B_i``; the platform centre
``C = (x, z)`` with ``B1 = C + d1 x`` and ``B2 = C - d2 x``.  Loop closure, one equation
per branch:

    g_i = ‖B_i - A_i‖² - Lb_i²,   A1 = (D1 + La1 cos q1, La1 sin q1),
                                   A2 = (-D2 + La2 cos q2, La2 sin q2).

The sign of ``z_Ai`` is the opposite of the printed one (see ``_points``).

The paper's nominal lengths are per branch: ``D_i = 0.275 m`` (half the motor distance
D), ``La = 0.4 m``, ``Lb = 0.6 m``, ``d_i = 0.055 m`` (half the platform width d), so
``D - d = 0.44 m`` (Table 1).  The end effector works below the motors (``z < 0``, the
sign taken in eq. 4).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validation import finite_array
from ..errors import InputError
from ..kinematics.closedloop import LoopMechanism
from ..model import Output, Poses, Variable

__all__ = [
    "PAR2_NAMES",
    "par2",
    "par2_circle_fkm",
    "par2_closed_loop_jacobian",
    "par2_closure",
    "par2_fkm_angles",
    "par2_fkm_coefficients",
    "par2_fkm_printed",
    "par2_jq11",
    "par2_jy",
    "par2_jy_eq18",
    "par2_jy_printed",
    "par2_kappa",
    "par2_kinematic_jacobians",
    "par2_link_directions",
]

PAR2_NAMES = ("D1", "La1", "Lb1", "d1", "D2", "La2", "Lb2", "d2")


def _points(q: NDArray, y: NDArray, trig: tuple | None = None) -> tuple[NDArray, NDArray]:
    """The elbows A1, A2; ``trig`` = (cos q, sin q) when the caller has them already."""
    D1, La1, _, _, D2, La2, _, _ = y
    c, s = trig if trig is not None else (np.cos(q), np.sin(q))
    # z_Ai = +La_i sin q_i: with the printed -La_i sin q_i (eq. 16, sec. 2.2) the joint ranges
    # of sec. 3 put the elbows above the motors with the forearms folded back (0-22°);
    # this sign gives arms pointing down and out, elbow angles 11-132° (docs/par2.md)
    A1 = np.stack([D1 + La1 * c[:, 0], La1 * s[:, 0]], axis=1)
    A2 = np.stack([-D2 + La2 * c[:, 1], La2 * s[:, 1]], axis=1)
    return A1, A2


def par2_closure(X: NDArray, q: NDArray, y: NDArray) -> NDArray:
    """``g(X, q, y)`` (eqs 2-3 in the geometry of eqs 15-16), vectorised over poses."""
    A1, A2 = _points(q, y)
    # B_i - A_i by components (no np.array of y's entries: certify runs this on enclosures)
    dx1, dz1 = X[:, 0] + y[3] - A1[:, 0], X[:, 1] - A1[:, 1]
    dx2, dz2 = X[:, 0] - y[7] - A2[:, 0], X[:, 1] - A2[:, 1]
    return np.stack([dx1**2 + dz1**2 - y[2] ** 2, dx2**2 + dz2**2 - y[6] ** 2], axis=1)


def par2_circle_fkm(q: ArrayLike, y: ArrayLike) -> NDArray:
    """Independent forward model: the lower intersection of the two circles that C must lie on
    (centres ``A1 - d1 x`` and ``A2 + d2 x``, radii ``Lb1``, ``Lb2``); NaN where they do not
    meet."""
    qv = np.atleast_2d(np.asarray(q, dtype=float))
    yv = np.asarray(y, dtype=float)
    return _circle_fkm(yv, *_points(qv, yv))


def _circle_fkm(yv: NDArray, A1: NDArray, A2: NDArray) -> NDArray:
    c1 = A1 - np.array([yv[3], 0.0])
    c2 = A2 + np.array([yv[7], 0.0])
    r1, r2 = yv[2], yv[6]
    dist = np.linalg.norm(c2 - c1, axis=1)
    a = (r1**2 - r2**2 + dist**2) / (2 * dist)
    with np.errstate(invalid="ignore"):
        h = np.sqrt(r1**2 - a**2)  # NaN where the circles do not meet: no assembly
    u = (c2 - c1) / dist[:, None]
    n = np.stack([-u[:, 1], u[:, 0]], axis=1)
    p1, p2 = c1 + a[:, None] * u + h[:, None] * n, c1 + a[:, None] * u - h[:, None] * n
    return np.where((p1[:, 1] < p2[:, 1])[:, None], p1, p2)


def par2_fkm_angles(q: ArrayLike) -> NDArray:
    """mechtol's joint angles ``q`` (k, 2) in the angle convention of the FKM section (sec. 2.2).

    That section writes ``x_A1 = D/2 + La cos q1``, ``z_Ai = -La sin q_i`` and (its ``q1``
    read as ``q2``) ``x_A2 = -D/2 - La cos q2``: branch 2 measured from ``-x``.  The same
    physical posture has ``q1' = -q1`` and ``q2' = q2 + π`` there.
    """
    qv = np.atleast_2d(np.asarray(q, dtype=float))
    return np.column_stack([np.mod(-qv[:, 0], 2 * np.pi), np.mod(qv[:, 1] + np.pi, 2 * np.pi)])


def par2_fkm_coefficients(
    q: ArrayLike, D: float, d: float, La: float, Lb: float, *, printed: bool = False
) -> dict[str, NDArray]:
    """The coefficients a, b, c, α, β, γ of eqs 4-5, per pose, in the FKM section's angles.

    ``q`` (k, 2) is in the convention of :func:`par2_fkm_angles`.  ``printed=True`` gives
    them as printed; otherwise as they follow from eqs 2-3 (subtracting eq. 3 from eq. 2
    gives ``x = a z + b``; putting that into eq. 2 gives ``α z² + β z + γ = 0``):

        a = La (sin q1 - sin q2) / (D - d + La (cos q1 + cos q2))         (as printed)
        b = (D - d) La (cos q1 - cos q2) / (2 (D - d + La (cos q1 + cos q2)))
        c = b - La cos q1 - (D - d)/2                                      (as printed)
        α = a² + 1,   β = 2 a c + 2 La sin q1,   γ = c² + (La sin q1)² - Lb²

    The printed ones have b without the 2, α = a + 1, cos q1 for sin q1 in β and γ, and no
    ``-Lb²`` in γ.
    """
    qv = np.atleast_2d(np.asarray(q, dtype=float))
    c1, s1 = np.cos(qv[:, 0]), np.sin(qv[:, 0])
    c2, s2 = np.cos(qv[:, 1]), np.sin(qv[:, 1])
    den = D - d + La * (c1 + c2)
    a = La * (s1 - s2) / den
    b = La * (c1 - c2) * (D - d) / den / (1 if printed else 2)
    c = b - La * c1 - (D - d) / 2
    if printed:
        alpha, beta, gamma = a + 1, 2 * a * c + 2 * La * c1, c**2 + (La * c1) ** 2
    else:
        alpha, beta, gamma = a**2 + 1, 2 * a * c + 2 * La * s1, c**2 + (La * s1) ** 2 - Lb**2
    return {"a": a, "b": b, "c": c, "alpha": alpha, "beta": beta, "gamma": gamma}


def par2_fkm_printed(
    q: ArrayLike, D: float, d: float, La: float, Lb: float, *, printed: bool = True
) -> NDArray:
    """Eqs 4-5, ``z = (-β - √(β² - 4αγ))/(2α)``, ``x = a z + b`` (NaN where complex).

    ``q`` (k, 2) is in the FKM section's angles (:func:`par2_fkm_angles`).  With
    ``printed=True`` (default) the coefficients are those printed, which do not give the
    forward model; ``printed=False`` uses the derived ones (see
    :func:`par2_fkm_coefficients`), which do.
    """
    k = par2_fkm_coefficients(q, D, d, La, Lb, printed=printed)
    alpha, beta, gamma = k["alpha"], k["beta"], k["gamma"]
    with np.errstate(invalid="ignore"):
        z = (-beta - np.sqrt(beta**2 - 4 * alpha * gamma)) / (2 * alpha)
    return np.stack([k["a"] * z + k["b"], z], axis=1)


def par2_jq11(
    X: ArrayLike, q1: ArrayLike, D: float, d: float, La: float, *, printed: bool = True
) -> NDArray:
    """``J_q11`` of eq. 11 in the paper's angles (``z_A1 = -La sin q1``), per pose.

    Printed: ``[(x - (D-d)/2) - La cos q1] La sin q1 + [z + La cos q1] La cos q1``.  The
    derivative of ½ × eq. 2 with respect to q1 has ``z + La sin q1`` in the second bracket
    (as eq. 11's ``J_q22`` has for branch 2); ``printed=False`` gives that.
    """
    Xv = np.atleast_2d(np.asarray(X, dtype=float))
    q = np.asarray(q1, dtype=float)
    x, z = Xv[:, 0], Xv[:, 1]
    second = np.cos(q) if printed else np.sin(q)
    return (x - (D - d) / 2 - La * np.cos(q)) * La * np.sin(q) + (z + La * second) * La * np.cos(q)


def par2(
    q: ArrayLike,
    *,
    D: float = 0.55,
    d: float = 0.11,
    La: float = 0.4,
    Lb: float = 0.6,
    labels: tuple[str, ...] = (),
) -> LoopMechanism:
    """PAR2 at the actuated poses ``q`` (k, 2), with the 8 per-branch lengths as variables.

    Defaults are the dimensions of Brahmia et al. 2022, sec. 4 (D_i = D/2 = 0.275 m,
    d_i = d/2 = 0.055 m, La = 0.4 m, Lb = 0.6 m).
    """
    qv = finite_array(np.atleast_2d(np.asarray(q, dtype=float)), "q", 2)
    y = np.array([D / 2, La, Lb, d / 2, D / 2, La, Lb, d / 2])
    guess = par2_circle_fkm(qv, y)  # the z < 0 assembly mode
    guess = np.where(np.isfinite(guess), guess, np.array([0.0, -Lb]))
    return LoopMechanism(
        name="PAR2",
        variables=tuple(Variable(n, float(v), "m", (0.0, np.inf)) for n, v in zip(PAR2_NAMES, y)),
        outputs=(Output("x", "m"), Output("z", "m")),
        poses=Poses(qv, labels, ("q1", "q2")),
        closure=par2_closure,
        assembly=guess,
        vector_y=True,  # the closure indexes y[i] and combines them elementwise
    )


def par2_link_directions(q: ArrayLike, y: ArrayLike) -> NDArray:
    """The unit vectors of eq. 15, ``h_i = OP_i/|OP_i|``, ``u_i = P_iA_i/|P_iA_i|``,
    ``v_i = A_iB_i/|A_iB_i|``, ``g_i = B_iC/|B_iC|``, computed from the points of the assembled
    posture: shape (k, 2, 8), columns ``h1, u1, v1, g1, h2, u2, v2, g2`` (x, z rows).

    These are the terms of eq. 17, ``δOC = δD_i h_i + δLa_i u_i + δLb_i v_i + δd_i g_i``.
    """
    qv = np.atleast_2d(np.asarray(q, dtype=float))
    yv = np.asarray(y, dtype=float)
    X = par2_circle_fkm(qv, yv)
    A1, A2 = _points(qv, yv)
    P1 = np.broadcast_to([yv[0], 0.0], X.shape)
    P2 = np.broadcast_to([-yv[4], 0.0], X.shape)
    B1, B2 = X + np.array([yv[3], 0.0]), X - np.array([yv[7], 0.0])

    def unit(v: NDArray) -> NDArray:
        return v / np.linalg.norm(v, axis=1)[:, None]

    cols = (P1, A1 - P1, B1 - A1, X - B1, P2, A2 - P2, B2 - A2, X - B2)
    return np.stack([unit(np.asarray(c)) for c in cols], axis=2)


def _psi(qv: NDArray, yv: NDArray) -> tuple[NDArray, NDArray]:
    """Forearm angles of eq. 16, ``v_i = -cos ψ_i x - sin ψ_i z``, from the geometry."""
    X = par2_circle_fkm(qv, yv)
    A1, A2 = _points(qv, yv)
    v1 = X + np.array([yv[3], 0.0]) - A1
    v2 = X - np.array([yv[7], 0.0]) - A2
    return np.arctan2(-v1[:, 1], -v1[:, 0]), np.arctan2(-v2[:, 1], -v2[:, 0])


def par2_jy(q: ArrayLike, y: ArrayLike) -> NDArray:
    """Eq. 18 from the real link directions (eq. 17): shape (k, 2, 8), rows (x, z), columns
    δD1, δLa1, δLb1, δd1, δD2, δLa2, δLb2, δd2.

    In mechtol's convention (``u_i = cos q_i x + sin q_i z``, correction 0; ``v_i = -cos ψ_i x
    - sin ψ_i z`` as eq. 16):

        x: [1,  cos q1, -cos ψ1, -1, -1,  cos q2, -cos ψ2, 1]
        z: [0,  sin q1, -sin ψ1,  0,  0,  sin q2, -sin ψ2, 0]

    The printed eq. 18 has ``(-cos q2, -sin q2)`` and ``(cos ψ2, -sin ψ2)`` for branch 2
    (a mirrored angle) and ``-sin q1`` (the printed sign of ``z_A1``).  Like eq. 17 it
    holds the forearm angles fixed and adds both branches: it is not the closed-loop
    sensitivity (:func:`par2_closed_loop_jacobian`).
    """
    qv = np.atleast_2d(np.asarray(q, dtype=float))
    yv = np.asarray(y, dtype=float)
    psi1, psi2 = _psi(qv, yv)
    q1, q2 = qv[:, 0], qv[:, 1]
    one, zero = np.ones_like(q1), np.zeros_like(q1)
    row_x = [one, np.cos(q1), -np.cos(psi1), -one, -one, np.cos(q2), -np.cos(psi2), one]
    row_z = [zero, np.sin(q1), -np.sin(psi1), zero, zero, np.sin(q2), -np.sin(psi2), zero]
    return np.stack([np.stack(row_x, -1), np.stack(row_z, -1)], axis=1)


def par2_jy_printed(q: ArrayLike, y: ArrayLike) -> NDArray:
    """The printed trigonometry of eq. 18 fed with mechtol's angles ``q`` and the ψ_i of
    eq. 16 (``v_i = -cos ψ_i x - sin ψ_i z``) from the geometry.

    Kept to document an error: against the real link directions (:func:`par2_jy`) its La1
    column is ``(u1x, -u1z)`` and its Lb2 column ``(-v2x, v2z)`` (mirrored); Lb1 and La2
    match up to sign.  Use :func:`par2_jy`.
    """
    qv = np.atleast_2d(np.asarray(q, dtype=float))
    psi1, psi2 = _psi(qv, np.asarray(y, dtype=float))
    return par2_jy_eq18(np.stack([qv[:, 0], qv[:, 1], psi1, psi2], axis=1))


def par2_jy_eq18(angles: ArrayLike) -> NDArray:
    """Eq. 18 exactly as printed, from four angles ``(q1, q2, ψ1, ψ2)`` (k, 4): (k, 2, 8)."""
    a = np.atleast_2d(np.asarray(angles, dtype=float))
    if a.shape[1] != 4:
        raise InputError(f"angles must have 4 columns (q1, q2, ψ1, ψ2), got shape {a.shape}")
    q1, q2, psi1, psi2 = a.T
    one, zero = np.ones_like(q1), np.zeros_like(q1)
    row_x = [one, np.cos(q1), -np.cos(psi1), -one, -one, -np.cos(q2), np.cos(psi2), one]
    row_z = [zero, -np.sin(q1), -np.sin(psi1), zero, zero, -np.sin(q2), -np.sin(psi2), zero]
    return np.stack([np.stack(row_x, -1), np.stack(row_z, -1)], axis=1)


def par2_closed_loop_jacobian(q: ArrayLike, y: ArrayLike) -> NDArray:
    """The closed-loop sensitivity ∂C/∂y (k, 2, 8) from the terms of eq. 17.

    In the closed loop each forearm turns, so eq. 17 of branch i holds up to ``Lb_i δv_i``,
    which is perpendicular to ``v_i``.  Projecting on ``v_i`` removes it:
    ``v_i · δC = v_i · (δD_i h_i + δLa_i u_i + δLb_i v_i + δd_i g_i)``, two equations for δC.
    Equals ``-(∂g/∂X)⁻¹ ∂g/∂y`` of the loop closure.
    """
    T = par2_link_directions(q, y)
    V = np.stack([T[:, :, 2], T[:, :, 6]], axis=1)  # rows v1, v2
    R = np.zeros((T.shape[0], 2, 8))
    R[:, 0, :4] = np.einsum("ki,kij->kj", V[:, 0], T[:, :, :4])
    R[:, 1, 4:] = np.einsum("ki,kij->kj", V[:, 1], T[:, :, 4:])
    return np.linalg.solve(V, R)


def par2_kinematic_jacobians(q: ArrayLike, y: ArrayLike) -> tuple[NDArray, NDArray]:
    """``J_x`` and ``J_q`` of eq. 12 (equiprojectivity), from the geometry: shapes (k, 2, 2).

    ``J_x`` rows are ``A_iB_i`` (x, z components); ``J_q`` is diagonal with
    ``(A1B1 × P1A1)·e_y`` and ``(A2B2 × P2A2)·(-e_y)``.
    """
    qv = np.atleast_2d(np.asarray(q, dtype=float))
    yv = np.asarray(y, dtype=float)
    A1, A2 = _points(qv, yv)
    return _jacobians(yv, _circle_fkm(yv, A1, A2), A1, A2)


def _jacobians(yv: NDArray, X: NDArray, A1: NDArray, A2: NDArray) -> tuple[NDArray, NDArray]:
    P1, P2 = np.array([yv[0], 0.0]), np.array([-yv[4], 0.0])
    e1 = X + np.array([yv[3], 0.0]) - A1
    e2 = X - np.array([yv[7], 0.0]) - A2

    def cross_y(a: NDArray, b: NDArray) -> NDArray:  # (a × b)·e_y for vectors in the xz plane
        return a[:, 1] * b[:, 0] - a[:, 0] * b[:, 1]

    Jx = np.stack([e1, e2], axis=1)
    Jq = np.zeros((len(X), 2, 2))
    Jq[:, 0, 0] = cross_y(e1, A1 - P1)
    Jq[:, 1, 1] = -cross_y(e2, A2 - P2)
    return Jx, Jq


def par2_kappa(q: ArrayLike, y: ArrayLike) -> NDArray:
    """κ_J of eq. 9: condition number of ``J⁻¹ = -J_q⁻¹ J_x`` (eq. 11), per pose."""
    Jx, Jq = par2_kinematic_jacobians(q, y)
    return cond_2x2(_adjugate(Jq) @ Jx)


def _adjugate(A: NDArray) -> NDArray:
    """``adj A`` of 2 × 2 matrices (..., 2, 2): ``A⁻¹ det A``, defined when A is singular."""
    out = np.empty_like(A)
    out[..., 0, 0], out[..., 1, 1] = A[..., 1, 1], A[..., 0, 0]
    out[..., 0, 1], out[..., 1, 0] = -A[..., 0, 1], -A[..., 1, 0]
    return out


def det_2x2(A: NDArray) -> NDArray:
    """``det A`` of 2 × 2 matrices (..., 2, 2)."""
    return A[..., 0, 0] * A[..., 1, 1] - A[..., 0, 1] * A[..., 1, 0]


def cond_2x2(A: NDArray) -> NDArray:
    """2-norm condition numbers of 2 × 2 matrices (..., 2, 2), in closed form (a batched SVD
    costs ten times more): ``σ_max / σ_min = (F + √(F² - 4D²)) / (2|D|)``, ``F = ‖A‖_F²``,
    ``D = det A``, with ``F² - 4D² = ((a-d)² + (b+c)²)((a+d)² + (b-c)²)`` (no cancellation
    near κ = 1); inf where A is singular.  Scale-free: ``cond(adj(B) C) = cond(B⁻¹C)``.

    Examples
    --------
    >>> A = np.array([[3.0, 1.0], [-2.0, 0.5]])
    >>> bool(np.isclose(cond_2x2(A), np.linalg.cond(A), rtol=1e-14))
    True
    """
    m = np.abs(A).max(axis=(-2, -1))
    A = A / np.where(m > 0, m, 1.0)[..., None, None]  # scale-free: no underflow in F or D
    a, b, c, d = A[..., 0, 0], A[..., 0, 1], A[..., 1, 0], A[..., 1, 1]
    F = a * a + b * b + c * c + d * d
    D = np.abs(a * d - b * c)
    root = np.sqrt(((a - d) ** 2 + (b + c) ** 2) * ((a + d) ** 2 + (b - c) ** 2))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        return np.where(D > 0, (F + root) / (2 * D), np.inf)
