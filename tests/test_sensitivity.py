"""Sensitivity analysis: Jacobians, relative variations, ellipsoids and cylindroids."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mechtol import (
    FunctionMechanism,
    InputError,
    Output,
    Poses,
    SingularPoseWarning,
    Variable,
    check_jacobian,
    sensitivity,
)
from mechtol.models import damper, damper_max_mass, planar_2r


def linear(A, relative=False, poses=None):
    """A mechanism f = A x (per pose), with analytic Jacobian A."""
    A = np.asarray(A, float)
    k = A.shape[0]
    n, l = A.shape[1:]
    return FunctionMechanism(
        name="linear",
        variables=tuple(
            Variable(f"x{i}", 2.0, "m", variation="relative" if relative else "absolute")
            for i in range(l)
        ),
        parameters=(),
        outputs=tuple(Output(f"f{i}", "m") for i in range(n)),
        poses=poses or Poses(np.arange(k, dtype=float)[:, None]),
        function=lambda x, p, q: np.einsum("knl,l->kn", A, x),
        jacobian_x=lambda x, p, q: A,
    )


def test_damper_jacobian_matches_the_printed_matrix():
    # Caro 2005, sec. 3, eq. 6: J_p = [[1, -1-α²], [0, α√(1-α²)]], α = M/M_max
    for alpha in (0.2, 0.5, 0.8):
        mech = damper(alpha * damper_max_mass())
        for method in ("central", "complex"):
            J = sensitivity(mech, wrt="parameters", jacobian=method).jacobians[0]
            paper = [[1, -1 - alpha**2], [0, alpha * np.sqrt(1 - alpha**2)]]
            assert np.allclose(J, paper, atol=1e-8)


def test_relative_variation_scales_columns_by_nominal():
    A = np.array([[[1.0, 3.0]]])
    absolute = sensitivity(linear(A)).jacobians
    relative = sensitivity(linear(A, relative=True)).jacobians
    assert np.allclose(relative, absolute * 2.0)  # nominal x = 2
    assert sensitivity(linear(A, relative=True)).names == ("δx0/x0", "δx1/x1")


def test_ellipsoid_semi_axes_are_bound_over_singular_values():
    A = np.array([[[2.0, 0.0], [0.0, 0.5]]])
    e = sensitivity(linear(A)).ellipsoid(1e-5)
    assert np.allclose(e.semi_axes, [0.5e-5, 2e-5])  # closed form: C/σ
    assert not e.is_cylindroid


def test_rank_deficient_pose_gives_a_cylindroid_and_a_warning_naming_it():
    A = np.array([[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], [[1.0, 1.0, 0.0], [1.0, 1.0, 0.0]]])
    with pytest.warns(SingularPoseWarning, match="P2"):
        s = sensitivity(linear(A))
    assert s.singular_poses == ("P2",)
    e = s.ellipsoid(1.0, "P2")
    assert e.rank == 1 and e.is_cylindroid
    assert np.isfinite(e.semi_axes[0]) and np.all(np.isinf(e.semi_axes[1:]))
    assert np.isclose(e.semi_axes[0], 0.5)  # closed form: σ1 = 2
    assert np.isinf(s.ri1[1]) and np.isfinite(s.ri1[0])


def test_more_variables_than_outputs_has_infinite_axes():
    # PAR2-like: 2 outputs, 4 variables -> 2 infinite semi-axes (Brahmia appendix, eq. 23)
    A = np.array([[[1.0, 2.0, 0.0, 1.0], [0.0, 1.0, 1.0, 0.0]]])
    e = sensitivity(linear(A)).ellipsoid(1.0)
    assert e.rank == 2 and np.sum(np.isinf(e.semi_axes)) == 2


def test_most_restrictive_pose_has_the_smallest_semi_axis():
    arm = planar_2r(5.61, 3.97, [(1, 5), (2, 7), (3, 7), (4, 6)])
    s = sensitivity(arm)
    axes = [e.smallest_semi_axis for e in s.ellipsoids(10e-6)]
    assert s.most_restrictive_pose == int(np.argmin(axes))


def test_check_jacobian_detects_a_wrong_analytic_jacobian():
    good = linear(np.array([[[1.0, 2.0]]]))
    assert check_jacobian(good).passed
    bad = FunctionMechanism(
        name="bad",
        variables=good.variables,
        parameters=(),
        outputs=good.outputs,
        poses=good.poses,
        function=good.function,
        jacobian_x=lambda x, p, q: np.array([[[1.0, 2.1]]]),
    )
    chk = check_jacobian(bad)
    assert not chk.passed and chk.worst[2] == "x1"


def test_wrong_length_and_non_finite_design_vectors_are_rejected():
    mech = linear(np.array([[[1.0, 2.0]]]))
    with pytest.raises(InputError, match="2 entries"):
        sensitivity(mech, x=[1.0, 2.0, 3.0])
    with pytest.raises(InputError, match=r"x\[1\] is nan"):
        sensitivity(mech, x=[1.0, float("nan")])
    with pytest.raises(InputError, match="inf"):
        sensitivity(mech, x=[float("inf"), 1.0])


@pytest.mark.parametrize("bound", [0.0, -1e-5, float("nan")])
def test_non_positive_accuracy_bound_is_rejected(bound):
    s = sensitivity(linear(np.array([[[1.0, 2.0]]])))
    with pytest.raises(InputError, match="performance bound C"):
        s.ellipsoid(bound)


def test_results_are_frozen_and_readable():
    s = sensitivity(linear(np.array([[[1.0, 2.0]]])))
    with pytest.raises(AttributeError):
        s.global_ri2 = 0.0
    with pytest.raises(ValueError):
        s.jacobians[0, 0, 0] = 1.0
    assert "RI2=" in repr(s) and s.to_dict()["global_ri2"] == pytest.approx(np.sqrt(5))


@settings(max_examples=25, deadline=None)
@given(st.permutations(range(4)))
def test_mechanism_ri2_is_invariant_to_pose_order(order):
    """Property: reordering the poses reorders per-pose results and keeps the global RI2."""
    targets = np.array([(1, 5), (2, 7), (3, 7), (4, 6)], float)
    a = sensitivity(planar_2r(5.61, 3.97, targets))
    b = sensitivity(planar_2r(5.61, 3.97, targets[list(order)]))
    assert np.isclose(a.global_ri2, b.global_ri2, rtol=1e-12)
    assert np.allclose(a.ri2[list(order)], b.ri2)


def test_jacobian_with_respect_to_variables_and_parameters_together():
    mech = damper(0.5 * damper_max_mass())
    J = sensitivity(mech, wrt="all", jacobian="complex").jacobians[0]
    Jp = sensitivity(mech, wrt="parameters", jacobian="complex").jacobians[0]
    assert J.shape == (2, 4) and np.allclose(J[:, 2:], Jp)


def test_complex_step_needs_a_complex_capable_function():
    mech = FunctionMechanism(
        name="real only",
        variables=(Variable("a", 1.0),),
        parameters=(),
        outputs=(Output("y"),),
        poses=Poses.single(),
        function=lambda x, p, q: np.array([[float(np.real(x[0])) ** 2]]),
    )
    with pytest.raises(InputError, match="complex-step"):
        sensitivity(mech, jacobian="complex")
    assert sensitivity(mech).jacobians[0, 0, 0] == pytest.approx(2.0)


def test_no_parameters_to_differentiate_is_a_clear_error():
    arm = planar_2r(5.61, 3.97, [(1, 5)])
    with pytest.raises(InputError, match="has no design parameters"):
        sensitivity(arm, wrt="parameters")


def test_performance_of_the_wrong_shape_is_rejected():
    mech = FunctionMechanism(
        name="liar",
        variables=(Variable("a", 1.0), Variable("b", 2.0)),
        parameters=(),
        outputs=(Output("y1"), Output("y2")),
        poses=Poses.single(),
        function=lambda x, p, q: np.array([[x[0] * x[1]]]),
    )
    with pytest.raises(InputError, match=r"liar: the performance function returned shape \(1, 1\)"):
        sensitivity(mech)


def test_pose_must_be_an_index_or_a_label():
    s = sensitivity(linear(np.array([[[1.0, 2.0]], [[2.0, 1.0]]])))
    for bad in (True, 1.7):
        with pytest.raises(InputError, match="index or a label"):
            s.ellipsoid(1.0, bad)
    with pytest.raises(InputError, match="unknown pose 'P9'"):
        s.ellipsoid(1.0, "P9")


def test_poses_must_be_two_dimensional():
    with pytest.raises(InputError, match=r"shape \(k, 1\)"):
        Poses(np.array([1.0, 2.0, 3.0]))


def test_ri1_with_more_variables_than_outputs_measures_the_output_directions():
    # documented choice (sensitivity Notes): RI1 = σ1/σ_min(n, l); the null space is the
    # cylindroid's infinite axes.  Closed form: J = [1, 0, 0] has σ1 = 1, so RI1 = 1.
    s = sensitivity(linear(np.array([[[1.0, 0.0, 0.0]]])))
    assert s.ri1[0] == 1.0 and np.sum(np.isinf(s.ellipsoid(1.0).semi_axes)) == 2
