"""Catalogue models: inverse kinematics, reachability errors."""

import numpy as np
import pytest

from mechtol import InputError, UnreachableTargetError
from mechtol.models import (
    damper,
    orthogonal_3r,
    orthogonal_3r_chain,
    orthogonal_3r_inverse,
    planar_2r,
    planar_2r_chain,
)


@pytest.mark.parametrize("elbow", [1, -1])
def test_planar_inverse_reaches_every_target(elbow):
    targets = np.array([(1, 5), (2, 7), (3, 7), (4, 6)], float)
    arm = planar_2r(5.61, 3.97, targets, elbow=elbow)
    assert np.allclose(planar_2r_chain(5.61, 3.97).forward(arm.poses.values)[:, :2], targets)


def test_planar_unreachable_point_names_point_and_distance():
    # closed form: the annulus of l1 = 5, l2 = 3 ends at radius 8, so (20, 0) is 12 outside
    with pytest.raises(UnreachableTargetError, match=r"target point 2 \(20, 0\).*12 outside") as e:
        planar_2r(5.0, 3.0, [(6.0, 0.0), (20.0, 0.0)])
    assert e.value.index == 1 and e.value.distance == pytest.approx(12.0)
    # inside the hole: radius 1 < |l1 - l2| = 2
    with pytest.raises(UnreachableTargetError, match="1 outside"):
        planar_2r(5.0, 3.0, [(1.0, 0.0)])


def test_orthogonal_3r_inverse_finds_every_posture():
    design = (1.0, 0.5, 2.0, 1.5)
    chain = orthogonal_3r_chain(*design)
    q_true = np.array([[0.3, -0.7, 1.1], [2.0, 0.4, -2.5], [-1.0, 1.9, 0.2]])
    for q in q_true:
        p = chain.forward([q])[0]
        sols = orthogonal_3r_inverse(*design, p)
        assert np.allclose(chain.forward(sols), p, atol=1e-9)
        # the generating configuration is among the solutions
        diff = np.angle(np.exp(1j * (sols - q)))
        assert np.min(np.max(np.abs(diff), axis=1)) < 1e-7
        assert len(sols) in (2, 4)  # orthogonal 3R: postures come in pairs, at most 4


def test_orthogonal_3r_unreachable_point_reports_distance():
    # independent computation (docs/derivations/orth3r_b.py, 300-start search): P3 = (5, 6, 2)
    # is 0.0528 outside
    with pytest.raises(UnreachableTargetError, match=r"\(5, 6, 2\).*0\.052") as e:
        orthogonal_3r(1.75, 2.5, 3.25, 2.5, [(1, 1, 1), (5, 6, 2)])
    assert e.value.index == 1 and e.value.distance == pytest.approx(0.0528, abs=1e-4)


def test_invalid_posture_index_is_rejected():
    with pytest.raises(InputError, match="posture 7 does not exist"):
        orthogonal_3r(1.75, 2.5, 3.25, 2.5, [(1, 1, 1)], postures=[7])


def test_damper_rejects_a_mass_above_m_max():
    with pytest.raises(InputError, match=r"M_max = 2\.533"):
        damper(3.0)


from hypothesis import assume, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=150, deadline=None)
@given(
    st.lists(st.floats(0.2, 3.0), min_size=4, max_size=4),
    st.lists(st.floats(-np.pi, np.pi), min_size=3, max_size=3),
    st.sampled_from([None, np.pi / 2, -np.pi / 2, 0.0, np.pi]),
)
def test_orthogonal_3r_inverse_recovers_every_configuration(design, q, theta2):
    """Property: q is among IK(FK(q)), including θ2 = ±π/2 where the postures meet."""
    if theta2 is not None:
        q[1] = theta2
    # d3 + d4 cos θ3 = 0 puts E on the axis of joint 2: θ2 is then arbitrary (a continuum of
    # solutions, excluded here and documented in orthogonal_3r_inverse)
    assume(abs(design[2] + design[3] * np.cos(q[2])) > 1e-6)
    chain = orthogonal_3r_chain(*design)
    p = chain.forward([q])[0]
    sols = orthogonal_3r_inverse(*design, p, measure_distance=False)
    assert np.allclose(chain.forward(sols), p, atol=1e-8)
    diff = np.angle(np.exp(1j * (sols - np.asarray(q))))
    assert np.min(np.max(np.abs(diff), axis=1)) < 1e-6


def test_planar_elbow_must_be_plus_or_minus_one():
    with pytest.raises(InputError, match="elbow must be 1 or -1"):
        planar_2r(5.0, 3.0, [(6.0, 0.0)], elbow=0)
