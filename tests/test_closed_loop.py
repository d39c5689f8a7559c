"""A closed-loop mechanism fits the same protocol: a four-bar linkage.

The performance is the rocker angle φ solving the loop closure g(φ; θ, y) = 0 at each
crank angle θ (the pose); its analytic sensitivity is the implicit-function derivative
dφ/dy = -(∂g/∂φ)⁻¹ ∂g/∂y, checked against central differences of the solved model.
"""

import numpy as np
import pytest

from mechtol import FunctionMechanism, Output, Poses, Variable, check_jacobian, sensitivity

# ground a0, crank a1, coupler a2, rocker a3 (m); a Grashof crank-rocker
NOMINAL = (0.4, 0.1, 0.35, 0.3)


def loop(phi, theta, y):
    """Loop closure: |B - A|² - a2² with A the crank tip and B the rocker tip."""
    a0, a1, a2, a3 = y
    ax, ay = a1 * np.cos(theta), a1 * np.sin(theta)
    bx, by = a0 + a3 * np.cos(phi), a3 * np.sin(phi)
    return (bx - ax) ** 2 + (by - ay) ** 2 - a2**2


def rocker_angle(x, p, poses):
    """Solve g = 0 for φ (Newton from the open assembly mode), vectorised over poses."""
    theta = poses[:, 0]
    phi = np.full_like(theta, 1.9)
    for _ in range(50):
        h = 1e-7
        g = loop(phi, theta, x)
        dg = (loop(phi + h, theta, x) - loop(phi - h, theta, x)) / (2 * h)
        phi = phi - g / dg
    return phi[:, None]


def implicit_jacobian(x, p, poses):
    """dφ/dy = -(∂g/∂φ)⁻¹ ∂g/∂y (implicit-function theorem), analytic partials."""
    a0, a1, a2, a3 = x
    theta = poses[:, 0]
    phi = rocker_angle(x, p, poses)[:, 0]
    ex = a0 + a3 * np.cos(phi) - a1 * np.cos(theta)
    ey = a3 * np.sin(phi) - a1 * np.sin(theta)
    g_phi = 2 * (ex * -a3 * np.sin(phi) + ey * a3 * np.cos(phi))
    g_y = np.stack(
        [
            2 * ex,
            2 * (ex * -np.cos(theta) + ey * -np.sin(theta)),
            -2 * a2 * np.ones_like(ex),
            2 * (ex * np.cos(phi) + ey * np.sin(phi)),
        ],
        axis=-1,
    )
    return (-g_y / g_phi[:, None])[:, None, :]


def four_bar():
    return FunctionMechanism(
        name="four-bar",
        variables=tuple(Variable(n, v, "m") for n, v in zip(("a0", "a1", "a2", "a3"), NOMINAL)),
        parameters=(),
        outputs=(Output("phi", "rad"),),
        poses=Poses(np.linspace(0, 2 * np.pi, 13)[:-1, None], coordinates=("theta",)),
        function=rocker_angle,
        jacobian_x=implicit_jacobian,
    )


def test_loop_is_closed_at_every_pose():
    mech = four_bar()
    phi = mech.performance(np.array(NOMINAL), np.array([]), mech.poses.values)[:, 0]
    assert np.allclose(loop(phi, mech.poses.values[:, 0], NOMINAL), 0.0, atol=1e-12)


def test_implicit_function_jacobian_equals_finite_differences_of_the_solved_loop():
    chk = check_jacobian(four_bar(), rtol=1e-6)
    assert chk.passed, chk


def test_closed_loop_sensitivity_and_indices():
    s = sensitivity(four_bar())
    assert s.jacobians.shape == (12, 1, 4)
    assert all(e.is_cylindroid for e in s.ellipsoids(1e-3))  # 1 output, 4 variables
    assert s.global_ri2 == pytest.approx(np.linalg.norm(s.stacked_jacobian, 2))
