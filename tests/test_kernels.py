"""Batched kernels: robustness indices of single and stacked Jacobians."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from mechtol import robustness_indices, stacked_robustness_indices

finite = st.floats(-10, 10, allow_nan=False, allow_infinity=False)


def test_indices_of_a_diagonal_matrix():
    # closed form: singular values of diag(3, 0.5) are 3 and 0.5
    ri1, ri2 = robustness_indices(np.diag([3.0, 0.5]))
    assert ri1 == 6.0 and ri2 == 3.0


def test_singular_matrix_has_infinite_ri1_without_division_warning():
    ri1, ri2 = robustness_indices(np.array([[1.0, 2.0], [2.0, 4.0]]))
    assert np.isinf(ri1) and np.isclose(ri2, 5.0)  # closed form: rank 1, σ = ‖(1,2)‖·‖(1,2)‖


def test_indices_are_batched_over_leading_dimensions():
    J = np.random.default_rng(0).normal(size=(4, 7, 3, 2))
    ri1, ri2 = robustness_indices(J)
    assert ri1.shape == ri2.shape == (4, 7)
    assert np.isclose(ri2[2, 5], np.linalg.norm(J[2, 5], 2))
    assert np.isclose(ri1[2, 5], np.linalg.cond(J[2, 5]))


@settings(max_examples=60, deadline=None)
@given(arrays(float, (5, 2, 3), elements=finite), st.permutations(range(5)))
def test_global_ri2_is_invariant_to_pose_order(J, order):
    """Property: RI2 of the stacked Jacobian (Caro eq. 10) does not depend on pose order."""
    a = stacked_robustness_indices(J)[1]
    b = stacked_robustness_indices(J[list(order)])[1]
    assert np.isclose(a, b, rtol=1e-10, atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(arrays(float, (4, 3, 2), elements=finite))
def test_stacked_ri2_equals_svd_of_the_stacked_matrix(J):
    """Property: the Gram-matrix route equals the SVD of [J1; …; Jk]."""
    direct = np.linalg.norm(J.reshape(-1, 2), 2)
    assert np.isclose(stacked_robustness_indices(J)[1], direct, rtol=1e-9, atol=1e-9)
