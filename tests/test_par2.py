"""PAR2 (Brahmia et al. 2022): forward model, printed formulas, closed-loop sensitivity."""

import numpy as np
import pytest

from mechtol import check_jacobian, numerical_jacobian, sensitivity
from mechtol.models import par2, par2_circle_fkm, par2_fkm_printed, par2_jy_printed

Y = np.array([0.275, 0.4, 0.6, 0.055] * 2)  # sec. 4: D_i, La_i, Lb_i, d_i (m)


@pytest.fixture(scope="module")
def poses():
    # the joint ranges of sec. 3: 19π/12 ≤ q1 ≤ 2π, π ≤ q2 ≤ 17π/12; keep the assembled ones
    rng = np.random.default_rng(0)
    q = np.column_stack(
        [rng.uniform(19 * np.pi / 12, 2 * np.pi, 80), rng.uniform(np.pi, 17 * np.pi / 12, 80)]
    )
    return q[np.isfinite(par2_circle_fkm(q, Y)[:, 0])][:40]


def test_loop_closure_fkm_equals_the_circle_intersection(poses):
    X = par2(poses).forward()
    # the lower of the two intersections: the assembly mode of the minus sign in eq. 4
    assert np.allclose(X, par2_circle_fkm(poses, Y), atol=1e-12)


def test_printed_fkm_does_not_give_the_forward_model(poses):
    # finding (docs/par2.md): eqs 4-5 as printed are complex (NaN) at most assembled poses
    # and far off elsewhere, so mechtol solves the loop closure (eqs 2-3) instead
    printed = par2_fkm_printed(poses, 0.55, 0.11, 0.4, 0.6)
    X = par2(poses).forward()
    assert np.mean(np.isnan(printed[:, 0])) > 0.5
    ok = np.isfinite(printed[:, 0])
    assert not np.allclose(printed[ok], X[ok], atol=1e-3)


def test_closed_loop_sensitivity_matches_finite_differences_of_the_fkm(poses):
    # issue 4: the closed-loop sensitivity matches finite differences of the non-linear FKM
    # to 1e-6 relative (the FKM here is the independent circle intersection)
    mech = par2(poses)
    J = sensitivity(mech).jacobians
    fd = numerical_jacobian(lambda y: par2_circle_fkm(poses, y), Y)
    assert np.max(np.abs(J - fd)) <= 1e-6 * np.max(np.abs(fd))
    assert check_jacobian(mech, rtol=1e-6).passed


def test_eq18_is_not_the_physical_sensitivity_but_explains_the_eigenvalues(poses):
    Jy = par2_jy_printed(poses, Y)
    J = sensitivity(par2(poses)).jacobians
    assert np.max(np.abs(Jy - J)) > 0.1 * np.max(np.abs(J))  # eq. 18 keeps ψ_i fixed
    # every column of eq. 18 is a unit vector, so the eigenvalues of J_yᵀJ_y sum to 8 at any
    # posture (closed form) — as the printed 0.5607 + 7.4393 = 8 do (sec. 4)
    ev = np.linalg.eigvalsh(np.einsum("kin,kjn->kij", Jy, Jy))
    assert np.allclose(ev.sum(axis=1), 8.0)
    assert 0.5607 + 7.4393 == pytest.approx(8.0)


def test_eq12_jacobians_agree_with_the_loop_closure_and_give_kappa(poses):
    from mechtol.models import par2_kappa, par2_kinematic_jacobians

    mech = par2(poses)
    X = mech.forward()
    gX, gq, _ = mech._partials(X, poses, Y)  # ∂g/∂X = 2 J_x, ∂g/∂q = -2 J_q (eq. 10's sign)
    Jx, Jq = par2_kinematic_jacobians(poses, Y)
    assert np.allclose(gX, 2 * Jx, atol=1e-8)
    assert np.allclose(np.abs(gq), np.abs(2 * Jq), atol=1e-8)  # equal up to the sign convention
    kappa = par2_kappa(poses, Y)
    assert np.allclose(kappa, np.linalg.cond(np.linalg.solve(gq, gX)), rtol=1e-8)
    assert np.all(kappa >= 1)


def test_inverse_model_recovers_the_joints(poses):
    mech = par2(poses)
    assert np.allclose(mech.inverse(mech.forward(), poses + 0.03), poses, atol=1e-10)


def test_par2_type_1_singularity_is_flagged():
    # branch 1 stretched (arm and forearm aligned, elbow angle π): |P1B1| = La + Lb; branch 2
    # reaches that C only for cos q1 < -0.22, outside the sec. 3 range (no matter here)
    q1 = 4.0
    B1 = np.array([0.275, 0.0]) + 1.0 * np.array([np.cos(q1), np.sin(q1)])
    C = B1 - [0.055, 0.0]
    B2, P2 = C - [0.055, 0.0], np.array([-0.275, 0.0])
    dist = np.linalg.norm(B2 - P2)  # A2: intersection of circles (P2, 0.4) and (B2, 0.6)
    a = (0.4**2 - 0.6**2 + dist**2) / (2 * dist)
    u = (B2 - P2) / dist
    A2 = P2 + a * u - np.sqrt(0.4**2 - a**2) * np.array([-u[1], u[0]])
    q2 = np.arctan2(A2[1], A2[0] - P2[0]) % (2 * np.pi)
    mech = par2([[q1, q2], [5.8, 3.5]])
    assert np.allclose(mech.forward()[0], C, atol=1e-6)
    s = mech.singularities()
    assert s.kind(0) in ("type 1", "type 3") and s.kind(1) is None
