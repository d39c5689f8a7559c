"""Eq. 3-4 of mechtol.certification.arcs: the joints' arcs enclosed by trapezoids, so a chain's
Jacobian over a sub-box is bounded by its values at the corner products."""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from random_chains import random_chain

from mechtol import Chain, DHRow, robot
from mechtol.certification import Region, arcs
from mechtol.certification.arcs import ARC_JOINTS, ARC_LIMIT, _corner_values, arc_upper
from mechtol.certification.bounds import (
    ROUNDING,
    ChainBounds,
    _jacobians,
    evaluate_boxes,
    full_errors,
    worst_corners,
)


@settings(max_examples=200, deadline=None)
@given(st.floats(1e-3, ARC_LIMIT), st.integers(0, 2**31), st.integers(2, 4))
def test_the_corners_enclose_every_point_of_the_arc(r, seed, k):
    """Eq. 3: ``a + b cos τ + c sin τ`` over ``|τ| ≤ r`` lies in the hull of the corner
    values of the trapezoid (``k = 2``) or of the polygon of ``k`` tangent sides (every
    linear functional peaks at a corner), from its samples at −r, 0, r."""
    gen = np.random.default_rng(seed)
    a, b, c = gen.normal(size=(3, 4))

    def f(t):
        return a + b * np.cos(t)[..., None] + c * np.sin(t)[..., None]

    T = f(np.array([-r, 0.0, r]))[None, :, :, None]  # (1 box, 3 samples, n = 4, l = 1)
    corners = _corner_values(T, np.array([[r]]), np.array([True]), np.array([k]))[0, :, :, 0]
    assert corners.shape == (k + 2, 4)
    arc = f(np.linspace(-r, r, 2001))
    U = gen.normal(size=(64, 4))
    assert np.all((arc @ U.T).max(0) <= (corners @ U.T).max(0) + 1e-12)
    assert np.allclose(corners[:2], T[0, [0, 2], :, 0])  # the ends are the arc's own


@st.composite
def wide_cases(draw):
    chain, names, d = random_chain(draw, 8)
    rows = chain.dof
    lo = np.array([draw(st.floats(-3, 3)) for _ in range(rows)])
    w = np.array([draw(st.floats(0, 2 * ARC_LIMIT)) for _ in range(rows)])
    return chain, names, d, Region(lo, lo + w), draw(st.sampled_from([(0, 1, 2), (0, 1), (2,)]))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(wide_cases(), st.integers(0, 2**31))
def test_eq4_is_above_the_full_model_everywhere_in_a_wide_box(case, seed):
    """Property: one sub-box as wide as eq. 3 takes (half-widths up to ARC_LIMIT, prismatic
    joints too): the bound is above the full-model error at random poses and corners, and
    above the linear model's exact worst corner there."""
    chain, names, d, region, rows = case
    b = ChainBounds.build(chain, names, rows, d, region)
    up = arc_upper(b, region.lo[None], region.hi[None])[0]
    gen = np.random.default_rng(seed)
    Q = region.sample(300, gen)
    S = np.where(gen.random((300, len(d))) < 0.5, -1.0, 1.0)
    S[150:] *= gen.random((150, len(d)))  # points inside the tolerance box too
    assert full_errors(b, Q, S).max() <= up
    from mechtol.certification.bounds import _jacobians

    assert worst_corners(_jacobians(b, Q, first_only=True), d)[0].max() <= up


def _puma_boxes(scale):
    chain = robot("puma560")
    names = [n for n in chain.parameter_names if n.startswith(("a", "d", "alpha"))][:12]
    region = Region.of([[0, 0], [-90, 0], [-60, 30], [-45, 45], [-60, 60], [0, 0]],
                       angle_unit="deg")  # fmt: skip
    b = ChainBounds.build(chain, names, (0, 1, 2), np.full(len(names), 1e-5), region)
    c = (region.lo + region.hi) / 2
    h = (region.hi - region.lo) / 2 * scale
    return b, c - h, c + h


def test_the_slack_is_second_order_and_far_below_eq2_on_wide_boxes(monkeypatch):
    """Property: with trapezoids only, the excess of eq. 4 over the worst found by a dense
    search of the box falls by a factor near 4 each time the box is halved (the trapezoid's
    slack is ~r²/8), and on a box half the region's size it is a small fraction of eq. 2's.
    The polygons of up to 4 sides (the default) are a third of the trapezoids' at most."""
    b, lo, hi = _puma_boxes(1.0)
    polygons = arc_upper(b, lo[None], hi[None])[0]
    monkeypatch.setattr(arcs, "ARC_SPAN", np.inf)  # 2 sides everywhere
    excess, taylor, dense = [], [], []
    gen = np.random.default_rng(5)
    for scale in (1.0, 0.5, 0.25):
        b, lo, hi = _puma_boxes(scale)
        region = Region(lo, hi)
        Q = np.concatenate([region.sample(4000, gen), region.lo[None], region.hi[None]])
        from mechtol.certification.bounds import _jacobians

        found = worst_corners(_jacobians(b, Q, first_only=True), b.tolerances)[0].max()
        dense.append(found)
        up = arc_upper(b, lo[None], hi[None])[0]
        assert found <= up
        excess.append(up / found - 1)
        taylor.append(evaluate_boxes(b, lo[None], hi[None]).upper[0] / found - 1)
    assert excess[0] / excess[1] > 2.5 and excess[1] / excess[2] > 2.5
    assert excess[1] < 0.2 * taylor[1]
    assert 0 < polygons / dense[0] - 1 < excess[0] / 3


def test_beyond_six_varying_joints_or_too_wide_a_joint_eq2_alone_bounds():
    """Eq. 4 is ∞ (eq. 2 stands) where 4^d corner searches would be too many, or where a
    revolute half-width exceeds ARC_LIMIT; within both, it is finite."""
    chain = Chain.from_dh([DHRow(a=0.3, alpha=1.0)] * (ARC_JOINTS + 1))
    names = ["a1", "a2", "alpha3"]
    narrow = Region(np.zeros(ARC_JOINTS + 1), np.full(ARC_JOINTS + 1, 0.2))
    b = ChainBounds.build(chain, names, (0, 1, 2), np.full(3, 1e-5), narrow)
    assert np.isinf(arc_upper(b, narrow.lo[None], narrow.hi[None])[0])
    hi = narrow.hi.copy()
    hi[:2] = 0.0  # five vary
    five = Region(narrow.lo, hi)
    b = ChainBounds.build(chain, names, (0, 1, 2), np.full(3, 1e-5), five)
    assert np.isfinite(arc_upper(b, five.lo[None], five.hi[None])[0])
    wide = Region(five.lo, np.where(hi > 0, 2.1 * ARC_LIMIT, 0.0))
    b = ChainBounds.build(chain, names, (0, 1, 2), np.full(3, 1e-5), wide)
    assert np.isinf(arc_upper(b, wide.lo[None], wide.hi[None])[0])


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 5), st.integers(1, 4), st.integers(15, 26), st.floats(0.0, 1.2),
       st.integers(0, 2**31))  # fmt: skip
def test_skipping_products_keeps_every_sub_box_maximum(boxes, g, l, level, seed):
    """``_largest`` searches, in a sub-box above ``enough``, only the products that could be
    its largest: each sub-box's maximum is the exact one of all its products (the angular
    sweep's, > 14 columns), and within ``enough`` its bound stays within ``enough``."""
    from mechtol.certification.arcs import _largest

    gen = np.random.default_rng(seed)
    per = 4 * g  # products per sub-box, in groups of g
    base = gen.normal(size=(boxes, 1, 3, l))
    M = (base + 0.05 * gen.normal(size=(boxes, per, 3, l))).reshape(-1, g, 3, l)
    w = gen.uniform(0.5, 1.5, l)
    exact = worst_corners(M.reshape(-1, 3, l), w)[0].reshape(boxes, per).max(axis=1)
    enough = float(level * np.median(exact))
    got = _largest(M, w, enough, boxes).reshape(boxes, per).max(axis=1)
    above = exact > enough
    assert np.array_equal(got[above], exact[above])
    assert np.all(got[~above] <= enough) and np.all(got[~above] >= exact[~above] * (1 - 1e-12))


def _margins(b, worst):
    """Eq. 4's value for a product whose exact worst is ``worst``: the remainder in ``δ`` and
    the rounding margins added."""
    return (worst + b.remainder) * (1 + ROUNDING) + b.margin


def _kr6_turn(names, base=()):
    chain = robot("kr6r900")
    fixed = np.deg2rad([-80.0, -20.0, 30.0, 45.0, 60.0])
    region = Region(np.r_[np.deg2rad(-60.0), fixed], np.r_[np.deg2rad(60.0), fixed])
    d = np.r_[np.full(len(names), 5e-6), np.full(len(base), 1e-6)]
    b = ChainBounds.build(chain, [*names, *base], (0, 1, 2), d, region)
    return b, region


def test_turning_the_first_joint_back_leaves_its_slack_to_the_base_columns(monkeypatch):
    """The KR 6's joint 1 over ±60°, the others fixed: without a base parameter toleranced the
    error's norm does not depend on it, and the turned Jacobian makes eq. 4 exact (the
    unturned one is the polygon's slack above); with the base's ``a0, alpha0`` too (1 µm,
    1 µrad), the bound stays above the full model at dense poses and corners, and below the
    unturned one."""
    post = ["a2", "d5", "alpha3", "theta4", "alpha6"]
    b, region = _kr6_turn(post)
    exact = worst_corners(_jacobians(b, region.center[None], first_only=True),
                          b.tolerances)[0][0]  # fmt: skip
    turned = arc_upper(b, region.lo[None], region.hi[None])[0]
    assert exact <= turned <= _margins(b, exact) * (1 + 1e-9)
    gen = np.random.default_rng(3)
    b, region = _kr6_turn(post, ["a0", "alpha0"])
    Q = region.sample(3000, gen)
    S = np.where(gen.random((3000, len(b.names))) < 0.5, -1.0, 1.0)
    found = max(full_errors(b, Q, S).max(),
                worst_corners(_jacobians(b, Q, first_only=True), b.tolerances)[0].max())
    with_base = arc_upper(b, region.lo[None], region.hi[None])[0]
    assert found <= with_base < found * 1.01
    monkeypatch.setattr(arcs, "_turning", lambda b, q: None)
    assert arc_upper(b, region.lo[None], region.hi[None])[0] > with_base * 1.01
    b, region = _kr6_turn(post)
    assert arc_upper(b, region.lo[None], region.hi[None])[0] > exact * 1.01


def test_a_planar_turn_only_where_the_weights_turn_with_it():
    """A planar 2R arm's x, y error over joint 1 (±90°): with ``W ∝ I`` turned back (eq. 4
    exact), with ``W = diag(2, 1)`` (a norm that turning changes) not, and sound either way."""
    chain = Chain.from_dh([DHRow(a=0.5), DHRow(a=0.3)])
    region = Region(np.array([-np.pi / 2, 0.4]), np.array([np.pi / 2, 0.4]))
    ups = []
    for W in (np.eye(2), np.diag([2.0, 1.0])):
        b = ChainBounds.build(chain, ["a2", "theta2"], (0, 1), [1e-5, 2e-5], region, W)
        Q = np.linspace(region.lo, region.hi, 2001)
        found = worst_corners(_jacobians(b, Q, first_only=True), b.tolerances)[0].max()
        ups.append(arc_upper(b, region.lo[None], region.hi[None])[0] / _margins(b, found) - 1)
        assert ups[-1] >= -1e-9
    assert ups[0] < 1e-9 < 1e-3 < ups[1]


def test_a_sub_box_bound_does_not_depend_on_the_others_of_its_batch():
    """A joint of (almost) no width in one sub-box, wide in another of the same call (its
    polygon of 4 sides): each gets the bound it gets alone, finite."""
    chain = Chain.from_dh([DHRow(a=0.3), DHRow(a=0.2)])
    b = ChainBounds.build(chain, ["a1", "a2", "theta2"], (0, 1, 2), [1e-4] * 3,
                          Region(np.zeros(2), np.array([1.0, 2.0])))  # fmt: skip
    lo, hi = np.array([[0.0, 0.0], [0.5, 0.5]]), np.array([[1.0, 2.0], [0.5 + 1e-200, 2.0]])
    both = arc_upper(b, lo, hi)
    assert np.all(np.isfinite(both))
    assert both[1] == arc_upper(b, lo[1:], hi[1:])[0]


def test_the_kr6_base_turns_about_z_for_an_xy_requirement():
    """The KR 6's base ``alpha0 = π`` leaves joint 1's axis z up to 1e-16: a requirement in
    x, y (and one weighting x, y alike) turns with it; the bound stays above dense samples."""
    chain = robot("kr6r900")
    fixed = np.deg2rad([-80.0, -20.0, 30.0, 45.0, 60.0])
    region = Region(np.r_[np.deg2rad(-60.0), fixed], np.r_[np.deg2rad(60.0), fixed])
    for rows, W in (((0, 1), None), ((0, 1, 2), np.diag([1.0, 1.0, 0.5]))):
        b = ChainBounds.build(chain, ["a2", "d5", "alpha3", "a0"], rows, [5e-6, 5e-6, 5e-6, 1e-6],
                              region, W)  # fmt: skip
        assert arcs._turning(b, region.lo) is not None
        Q = np.linspace(region.lo, region.hi, 2001)
        found = worst_corners(_jacobians(b, Q, first_only=True), b.tolerances)[0].max()
        assert found <= arc_upper(b, region.lo[None], region.hi[None])[0] < found * 1.01
