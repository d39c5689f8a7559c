"""certify on the PUMA 560 (position, 11 tolerances, four joints varying): the motivating
counterexample of issue 13 and the bound's tightness against an independent search."""

from pathlib import Path

import numpy as np
import pytest

from mechtol import ChainMechanism, Poses, synthesize_tolerances, validate_box
from mechtol.certification import Region, certify, search_worst
from mechtol.study import load_study

PUMA = Path(__file__).resolve().parents[1] / "examples" / "puma560_dh.toml"
C = 50e-6


@pytest.fixture(scope="module")
def case():
    study = load_study(PUMA)
    region = Region.of([[0, 0], [0, 90], [-90, 0], [-45, 45], [-45, 45], [0, 0]],
                       angle_unit="deg")  # fmt: skip
    mech = study.mechanism.with_poses(Poses(region.sample(40, 1)))
    box = synthesize_tolerances(mech, C, minimum=study.minimum)  # at 40 sampled postures
    return mech, region, box.tolerances


def test_a_table_synthesised_at_40_postures_is_violated_between_them(case):
    # regression values of this run: the exact box holds at its 40 postures (error = C at the
    # binding ones) but not between them; certify finds a pose and corner above C
    mech, region, d = case
    assert validate_box(mech, d, C * (1 + 1e-6)).linear.passed
    c = certify(mech, d, region, C)
    assert c.verdict == "violated" and c.counterexample["error_m"] > C
    # re-evaluated independently: every corner with the full model at that pose
    at = ChainMechanism(mech.chain, mech.variables_map, Poses(c.pose[None]), mech.axes)
    v = validate_box(at, d, C)
    assert v.corners_visited == 2**11 and v.worst_nonlinear * C >= c.sampled_worst * (1 - 1e-12)
    over = {n: mech.chain.values[n] + s * t
            for n, s, t in zip(mech.variables_map.values(), c.corner, d)}  # fmt: skip
    e = mech.chain.forward(c.pose[None], over) - mech.chain.forward(c.pose[None])
    assert np.linalg.norm(e) == pytest.approx(c.sampled_worst, rel=1e-12)


def test_the_bound_is_within_2_percent_of_dense_sampling_and_local_maximisation(case):
    mech, region, d = case
    c = certify(mech, d, region, C, rtol=0.015)
    found = search_worst(mech, d, region, samples=2000, starts=4, rng=3)
    best = max(found.error, c.sampled_worst)
    assert found.error <= c.bound and c.sampled_worst <= c.bound
    assert c.bound <= 1.02 * best
