"""Serial chains from standard DH, modified DH and URDF; the catalogue; inverse kinematics."""

import numpy as np
import pytest

from mechtol import ChainMechanism, InputError, Poses, check_jacobian, numerical_jacobian
from mechtol.errors import UnreachableTargetError
from mechtol.kinematics.chains import Chain, DHRow, Origin
from mechtol.kinematics.inverse import inverse_kinematics
from mechtol.kinematics.robots import ROBOTS, robot, urdf_path
from mechtol.kinematics.urdf import read_urdf
from mechtol.models import orthogonal_3r_chain

RNG = np.random.default_rng(0)


def test_zero_poses_match_the_published_forward_kinematics():
    # UR5 at q = 0 (UR's DH): (a2 + a3, -(d4 + d6), d1 - d5) = (-0.81725, -0.19145, -0.005491)
    assert robot("ur5").forward(np.zeros((1, 6)))[0] == pytest.approx(
        [-0.81725, -0.19145, -0.005491], abs=1e-12
    )
    # PUMA 560 at q = 0 (Corke 1996, fkine(qz)): (a2 + a3, -d3, d4) = (0.4521, -0.15005, 0.4318)
    assert robot("puma560").forward(np.zeros((1, 6)))[0] == pytest.approx(
        [0.4521, -0.15005, 0.4318], abs=1e-12
    )


@pytest.mark.parametrize("name", ["ur5", "puma560"])
def test_dh_and_urdf_descriptions_of_the_same_robot_agree(name):
    q = RNG.uniform(-3, 3, (200, 6))
    dh, urdf = robot(name), read_urdf(urdf_path(name))
    assert dh.forward(q) == pytest.approx(urdf.forward(q), abs=1e-12)
    assert np.allclose(dh.pose(q)[1], urdf.pose(q)[1], atol=1e-12)
    assert urdf.dof == 6 and urdf.limits.shape == (6, 2)


def test_modified_dh_chain_equals_the_existing_serial_chain():
    q = RNG.uniform(-3, 3, (50, 3))
    old = orthogonal_3r_chain(1.75, 2.5, 3.25, 2.5)
    assert robot("orthogonal3r").forward(q) == pytest.approx(old.forward(q), abs=1e-12)


def _mixed_chain():
    """Revolute and prismatic joints, a base and a tool transform, standard DH."""
    rows = [DHRow(theta=0.1, d=0.3, a=0.05, alpha=np.pi / 2),
            DHRow(d=0.2, a=0.4, joint="prismatic"), DHRow(a=0.3, alpha=-0.4)]  # fmt: skip
    return Chain.from_dh(rows, base=Origin((0.1, -0.2, 0.3), (0.1, 0.2, -0.3)),
                         tool=Origin((0.0, 0.05, 0.12), (0.3, -0.2, 0.1)))  # fmt: skip


@pytest.mark.parametrize(
    "chain",
    [_mixed_chain(), robot("ur5"), read_urdf(urdf_path("puma560")),
     Chain.from_mdh([DHRow(alpha=0.3, d=0.2, theta=0.1, r=0.4), DHRow(d=0.5, joint="prismatic")])],
)  # fmt: skip
def test_analytic_parameter_jacobian_equals_finite_differences(chain):
    q = RNG.uniform(-2, 2, (6, chain.dof))
    names = chain.parameter_names
    x0 = np.array([chain.values[n] for n in names])
    J = chain.parameter_jacobian(q, names)
    fd = numerical_jacobian(lambda x: chain.forward(q, dict(zip(names, x))), x0)
    assert np.abs(J - fd).max() < 1e-8
    Jq = chain.kinematic_jacobian(q)
    fdq = np.stack([numerical_jacobian(lambda v: chain.forward(v[None])[0], qi) for qi in q])
    assert np.abs(Jq - fdq).max() < 1e-8


def test_orientation_rows_with_a_length_scale_match_the_full_model():
    chain = _mixed_chain()
    names = list(chain.parameter_names)
    mech = ChainMechanism(chain, {n: n for n in names}, Poses(RNG.uniform(-2, 2, (5, 3))),
                          orientation_scale=0.25)  # fmt: skip
    assert [o.name for o in mech.outputs][3:] == ["Lωx", "Lωy", "Lωz"]
    assert check_jacobian(mech).passed  # analytic L δω = finite differences of L·rotvec
    with pytest.raises(InputError, match="orientation_scale=-1"):
        ChainMechanism(chain, {"a1": "a1"}, Poses(np.zeros((1, 3))), orientation_scale=-1)


def test_inverse_kinematics_finds_every_posture_and_names_an_unreachable_target():
    arm = robot("planar2r")
    sol = inverse_kinematics(arm, [[6.0, 2.0]], axes="xy")
    assert len(sol.postures[0]) == 2  # elbow up and down
    assert np.allclose(arm.forward(sol.postures[0])[:, :2], [6.0, 2.0], atol=1e-9)
    puma = robot("puma560")
    q = RNG.uniform(puma.limits[:, 0], puma.limits[:, 1], (8, 6))
    sol = inverse_kinematics(puma, puma.forward(q))
    for p, t in zip(sol.postures, puma.forward(q)):
        assert np.allclose(puma.forward(p), t, atol=1e-9)
        assert np.all((p >= puma.limits[:, 0]) & (p <= puma.limits[:, 1]))
    with pytest.raises(UnreachableTargetError, match=r"target point 2 \(20, 0\)") as err:
        inverse_kinematics(arm, [[6.0, 2.0], [20.0, 0.0]], axes="xy")
    assert err.value.index == 1 and err.value.distance == pytest.approx(20 - 9.58, abs=1e-6)


def test_catalogue_cites_its_sources_and_refuses_unknown_names():
    for name in ROBOTS:
        assert robot(name).source == ROBOTS[name]
    with pytest.raises(InputError, match="unknown robot 'kuka'; the catalogue has puma560"):
        robot("kuka")


@pytest.mark.parametrize(
    "text, match",
    [
        ("<robot><joint name='j'><parent link='a'/></joint></robot>", r":1: joint 'j' needs"),
        ("<robot name='r'>\n<link name='a'/><link name='b'/>\n<joint name='j' type='revolute'>"
         "<parent link='a'/><child link='b'/>\n<origin xyz='0 0'/></joint></robot>",
         r":4: xyz='0 0' must be 3 finite numbers"),
        ("<robot><link name='a'/>", r":1: not valid XML"),
        ("<robot><link name='a'/><link name='b'/><joint name='j' type='floating'><parent link='a'/>"
         "<child link='b'/></joint></robot>", r"type 'floating'"),
    ],
)  # fmt: skip
def test_bad_urdf_names_file_and_line(tmp_path, text, match):
    f = tmp_path / "bad.urdf"
    f.write_text(text)
    with pytest.raises(InputError, match=match):
        read_urdf(f)


def test_urdf_tip_selection(tmp_path):
    with pytest.raises(InputError, match="unknown tip link 'hand'"):
        read_urdf(urdf_path("ur5"), tip="hand")
    short = read_urdf(urdf_path("ur5"), tip="link3")  # joints 1-3 only
    assert short.dof == 3


@pytest.mark.parametrize("name", ["puma560", "ur5", "panda"])
def test_the_design_pose_grid_is_the_row_sweep(name):
    """forward_grid (addition formulas, broadcasting) against Chain.pose on every
    (design, pose) row, position and rotation, with every parameter perturbed; and
    ChainMechanism.performance_batch with orientation rows against its paired form."""
    from mechtol.kinematics.grid import forward_grid
    from mechtol.kinematics.mechanism import ChainMechanism
    from mechtol.kinematics.robots import robot
    from mechtol.model import Poses

    chain = robot(name)
    rng = np.random.default_rng(7)
    q = rng.uniform(-2, 2, (9, chain.dof))
    names = list(chain.parameter_names)
    m = 5
    designs = {n: chain.values[n] + rng.normal(scale=1e-3, size=m) for n in names}
    P, R = forward_grid(chain, q, designs, rotation=True)
    over = {n: np.repeat(v, len(q)) for n, v in designs.items()}
    p_ref, R_ref = chain.pose(np.tile(q, (m, 1)), over)
    assert np.abs(P.reshape(-1, 3) - p_ref).max() < 1e-13
    assert np.abs(R.reshape(-1, 3, 3) - R_ref).max() < 1e-13
    mech = ChainMechanism(chain, {n: n for n in names[:8]}, Poses(q), orientation_scale=0.5)
    x0 = np.array([chain.values[n] for n in names[:8]])
    X = x0 + rng.normal(scale=1e-3, size=(m, 8))
    F = mech.performance_batch(X, np.zeros(0), q)
    for i in range(m):
        want = mech.performance_paired(np.tile(X[i], (len(q), 1)), np.zeros(0), q)
        assert np.abs(F[i] - want).max() < 1e-13
