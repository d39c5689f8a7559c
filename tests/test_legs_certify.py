"""certify on a platform on legs: the chains entry by entry over enclosures, the legs'
postures enclosed over a box of poses, and the certificate of a UPS platform checked against
the hexapod model of the same machine (its own closure and Newton solve)."""

from __future__ import annotations

import numpy as np
import pytest
from test_legs import A_UPS, B_UPS, HOME, TOOL, _rus_legs, _ups_names

from mechtol import synthesize_tolerances
from mechtol.certification import Region, certify
from mechtol.certification.balls import Ball
from mechtol.errors import InputError
from mechtol.kinematics.chains import Chain, DHRow, Origin
from mechtol.kinematics.elementwise import chain_deviation, chain_tip
from mechtol.models.hexapod import gough_stewart
from mechtol.models.legs import legged_platform, ups_leg
from mechtol.models.legs_enclosed import enclosed

CHAINS = [
    Chain.from_origins([("j1", Origin((0.1, 0.2, 0.3), (0.1, 0.2, 0.3)), (0.3, 0.4, 0.5),
                         "revolute"),
                        ("j2", Origin((0.4, 0, 0.1), (0, 0.5, 0)), (0, 0, 1), "prismatic"),
                        ("j3", Origin((0.2, 0.1, 0), (0.3, 0, 0)), (1, 1, 0), "revolute")],
                       tool=Origin((0.05, 0, 0.1), (0, 0, 0))),
    Chain.from_dh([DHRow(0.1, 0.2, 0.3, 0.4), DHRow(0.2, 0, 0.5, 1.2),
                   DHRow(0, 0, 0, 0, joint="prismatic")], base=Origin((0.3, 0.1, 0), (0, 0, 0.2))),
    Chain.from_mdh([DHRow(alpha=0.3, d=0.2, theta=0.1, r=0.05), DHRow(alpha=1.0, d=0.4),
                    DHRow(r=0.1, joint="prismatic")]),
]  # fmt: skip


@pytest.mark.parametrize("chain", CHAINS, ids=["urdf", "dh", "mdh"])
def test_a_chain_entry_by_entry_is_the_chain(chain):
    rng = np.random.default_rng(3)
    q, dq = rng.uniform(-1, 1, (6, 3)), rng.uniform(-1e-4, 1e-4, (6, 3))
    names = list(chain.values)
    dp = {n: float(rng.uniform(-1e-4, 1e-4)) for n in names}
    over = {n: chain.values[n] + dp[n] for n in names}
    tip = np.stack(np.broadcast_arrays(*chain_tip(chain, list(q.T), chain.values)), axis=1)
    assert tip == pytest.approx(chain.forward(q), abs=1e-15)
    moved = np.stack(chain_deviation(chain, list(q.T), list(dq.T), dp), axis=1)
    assert moved == pytest.approx(chain.forward(q + dq, over) - chain.forward(q), abs=1e-15)
    # over balls: every point of the box inside, the deviation's radius of the deviations'
    # size (a difference of two tips would be of the joints' box's)
    r = 1e-2
    box = np.stack(chain_deviation(chain, [Ball(c, r) for c in q.T],
                                   [Ball(c, 1e-5) for c in dq.T],
                                   {n: Ball(v, 1e-6) for n, v in dp.items()}), axis=1)  # fmt: skip
    assert box.r.max() < 0.05 * r
    for _ in range(200):
        qs, dqs = q + rng.uniform(-r, r, q.shape), dq + rng.uniform(-1e-5, 1e-5, q.shape)
        ps = {n: chain.values[n] + dp[n] + rng.uniform(-1e-6, 1e-6) for n in names}
        exact = chain.forward(qs + dqs, ps) - chain.forward(qs)
        assert np.all((box.lo <= exact) & (exact <= box.hi))


@pytest.mark.parametrize("kind", ["ups", "rus"])
def test_the_legs_postures_are_enclosed_over_a_box_with_their_slopes(kind):
    if kind == "ups":
        legs = [ups_leg(B_UPS[i], A_UPS[i], A_UPS[i] + [0, 0, 0.8]) for i in range(6)]
        c, r = np.array([0.0, 0.0, 0.8, 0.0, 0.0, 0.0]), 2e-3
    else:
        legs, c, r = _rus_legs(), HOME, 1e-4
    closure = enclosed(legged_platform(legs, [c], tool=TOOL)).closure
    balls = closure.posture_balls(Ball.seeded(c[None], r, 0, 6))
    rng = np.random.default_rng(1)
    Q = c + rng.uniform(-r, r, (300, 6))
    Q[:64] = c + r * (2 * (np.arange(64)[:, None] >> np.arange(6) & 1) - 1)  # the vertices
    th, h = closure.postures(Q), 1e-7
    slope = np.stack([(closure.postures(Q + h * e) - closure.postures(Q - h * e)) / (2 * h)
                      for e in np.eye(6)], axis=-1)  # (k, legs, joints, 6)  # fmt: skip
    for i, leg in enumerate(balls):
        for j, b in enumerate(leg):
            assert np.isfinite(b.r[0]) and b.r[0] < 0.1
            assert np.all((b.lo[0] <= th[:, i, j]) & (th[:, i, j] <= b.hi[0]))
            assert np.all((b.dlo[0] - 1e-6 <= slope[:, i, j]) & (slope[:, i, j] <= b.dhi[0] + 1e-6))


def test_a_ups_platform_on_legs_is_certified_as_its_hexapod():
    w = np.array([1e-3, 1e-3, 1e-3, *np.radians([0.1, 0.1, 0.1])])
    c = np.array([0.0, 0.0, 0.8, 0.0, 0.0, 0.0])
    region = Region(c - w, c + w)
    corners = c + w * (2 * (np.arange(64)[:, None] >> np.arange(6) & 1) - 1)
    legs = [ups_leg(B_UPS[i], A_UPS[i], A_UPS[i] + c[:3]) for i in range(6)]
    hexa = gough_stewart(B_UPS, A_UPS, corners, tool=[0, 0, 0.1])
    box = synthesize_tolerances(hexa, 20e-6, minimum=0.1e-6)
    t = np.array(box.tolerances) * 0.95
    pairs = {k: v for i in range(1, 7) for k, v in _ups_names(i).items()}
    mech = legged_platform(legs, corners, tool=[0, 0, 0.1],
                           vary=tuple(pairs[v.name] for v in hexa.variables))  # fmt: skip
    cert = certify(mech, t, region, 20e-6)
    assert cert.certified and cert.sampled_worst <= cert.bound <= 20e-6
    # the hexapod model, its own closure and Newton, at random poses and corners of the box
    # (and every vertex of the region): never above the legs' bound
    rng = np.random.default_rng(4)
    Q = np.vstack([corners, c + rng.uniform(-1, 1, (200, 6)) * w])
    probe = gough_stewart(B_UPS, A_UPS, Q, tool=[0, 0, 0.1])
    y0 = np.array([v.nominal for v in probe.variables])
    worst = 0.0
    for s in rng.choice([-1.0, 1.0], size=(40, len(t))):
        worst = max(worst, float(np.linalg.norm(probe.forward(y0 + s * t)[:, :3], axis=1).max()))
    assert worst <= cert.bound * (1 + 1e-9)
    assert cert.bound <= 1.05 * certify(hexa, t, region, 20e-6).bound  # as tight, nearly


def test_a_region_a_leg_cannot_reach_is_refused_with_the_pose():
    mech = legged_platform(_rus_legs(), [HOME], tool=TOOL)
    far = HOME + np.array([0, 0, 0.5, 0, 0, 0])  # the rods are 0.55 m: out of reach
    region = Region(HOME, far)
    with pytest.raises(InputError, match=r"platform on legs: leg \d cannot reach its platform "
                                         r"joint at q = \[0, 0, 0\.\d+"):
        certify(mech, np.full(len(mech.variables), 1e-7), region, 20e-6)
