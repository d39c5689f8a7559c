"""The tolerance problem: one entry point for every verb, built once, corners computed once."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mechtol.tolerancing.problem as problem_module
from mechtol import (
    METHODS,
    Accuracy,
    CostModel,
    FunctionMechanism,
    InputError,
    MechtolError,
    Output,
    Poses,
    ToleranceProblem,
    Variable,
    compare_methods,
    monte_carlo,
    sensitivity,
    synthesize_tolerances,
    validate_box,
    worst_case,
)


def linear_mechanism(A, nominal, variations):
    """``f_k = A_k x`` at pose k (one pose coordinate: the pose index)."""
    A = np.asarray(A, dtype=float)
    k, n, _ = A.shape
    variables = tuple(
        Variable(f"v{j + 1}", float(x), "m", variation=v)
        for j, (x, v) in enumerate(zip(nominal, variations))
    )
    return FunctionMechanism(
        name="linear",
        variables=variables,
        parameters=(),
        outputs=tuple(Output(f"y{i + 1}", "m") for i in range(n)),
        poses=Poses(np.arange(k, dtype=float)[:, None]),
        function=lambda x, p, q: np.einsum("knl,l->kn", A[q[:, 0].real.astype(int)], x),
    )


# the reproducer of the redesign issue: three relative variables of nominal values
# (0.3, 2, 5), two poses, C = 0.1
A_REPRO = [[[1, 0.5, -0.2], [0.3, -1, 0.4]], [[0.2, 1, 0.7], [-0.8, 0.1, 1]]]


def test_the_sensitivity_path_keeps_nominal_values_and_units():
    m = linear_mechanism(A_REPRO, (0.3, 2, 5), ("relative",) * 3)
    for method in ("caro-modified", "exact"):
        boxes = [
            synthesize_tolerances(src, 0.1, method=method)
            for src in (m, sensitivity(m), ToleranceProblem.of(m, 0.1))
        ]
        for b in boxes[1:]:
            assert np.array_equal(b.tolerances, boxes[0].tolerances)
            assert b.names == ("v1", "v2", "v3") and b.units == ("1", "1", "1")
    # eq. 26 uses ‖Ŷ‖ of the nominal values 0.3, 2, 5 (‖Ŷ‖² = 29.09), not of ones (3): the
    # floor 1/(K2 ‖Ŷ/C‖²) changes the box; it differs from the unit-nominal array form
    P = ToleranceProblem.of(m, 0.1)
    assert P.nominal.tolist() == [0.3, 2, 5]
    unit = synthesize_tolerances(np.asarray(P.jacobians), 0.1, method="caro-modified")
    assert not np.allclose(unit.tolerances, boxes[0].tolerances, rtol=1e-3)


@st.composite
def problems(draw):
    k, n, l = draw(st.integers(1, 3)), draw(st.integers(2, 3)), draw(st.integers(2, 4))
    seed = draw(st.integers(0, 2**31))
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(k, n, l))
    nominal = rng.uniform(0.5, 5.0, l)
    variations = tuple(draw(st.sampled_from(["absolute", "relative"])) for _ in range(l))
    return linear_mechanism(A, nominal, variations)


def _outcome(fn, *args, **kw):
    try:
        return fn(*args, **kw)
    except MechtolError as exc:  # a refusal must be the same refusal on every path
        return type(exc).__name__ + ": " + str(exc)


@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(problems())
def test_every_method_gives_the_same_box_from_every_source(m):
    """Property: synthesize(m) == synthesize(sensitivity(m)) == synthesize(problem), for
    absolute and relative variables and every method."""
    C = 0.1
    problem = ToleranceProblem.of(m, C)
    s = sensitivity(m)
    for method in METHODS:
        opts = {"reduce": ("v1",)} if method == "brahmia" else None
        out = [
            _outcome(synthesize_tolerances, src, C, method=method, options=opts)
            for src in (m, s, problem)
        ]
        if isinstance(out[0], str):
            assert out[1] == out[0] and out[2] == out[0]
            continue
        for b in out[1:]:
            assert np.array_equal(b.tolerances, out[0].tolerances), method
            assert b.names == out[0].names and b.units == out[0].units


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(problems())
def test_validation_and_monte_carlo_agree_from_every_source(m):
    """Property: validate_box and monte_carlo give the same numbers from the mechanism and
    from its problem (and, for the linear Monte Carlo, from its sensitivity)."""
    C = 0.1
    problem = ToleranceProblem.of(m, C)
    d = synthesize_tolerances(problem).tolerances
    a, b = validate_box(m, d, C), validate_box(problem, d)
    assert np.array_equal(a.linear.errors, b.linear.errors)
    assert np.array_equal(a.nonlinear_errors, b.nonlinear_errors)
    for model in ("linear", "nonlinear"):
        runs = [monte_carlo(src, d, C, samples=500, rng=3, model=model) for src in (m, problem)]
        if model == "linear":
            runs.append(monte_carlo(sensitivity(m), d, C, samples=500, rng=3))
        for r in runs[1:]:
            assert np.array_equal(r.sample_errors, runs[0].sample_errors)


def test_corners_are_computed_once_per_pose_for_every_verb(monkeypatch):
    calls = []
    real = problem_module.candidate_corners_batch
    monkeypatch.setattr(  # counts the poses whose corners are enumerated
        problem_module, "candidate_corners_batch", lambda J: calls.extend([1] * len(J)) or real(J)
    )
    rng = np.random.default_rng(4)
    m = linear_mechanism(rng.normal(size=(5, 3, 6)), rng.uniform(1, 2, 6), ("absolute",) * 6)
    problem = ToleranceProblem.of(m, 0.1)
    box = synthesize_tolerances(problem)
    validate_box(problem, box)
    worst_case(problem, box)
    compare_methods(problem, methods=("exact", "sufficient", "caro-modified"))
    # a new bound keeps the corners (they do not depend on C); a new weighting does not
    synthesize_tolerances(problem.with_accuracy(0.2))
    assert len(calls) == 5
    synthesize_tolerances(problem.with_accuracy(Accuracy(0.1, weights=[1, 2, 3])))
    assert len(calls) == 10


def test_problem_refusals_are_clear():
    J = np.random.default_rng(0).normal(size=(2, 2, 3))
    with pytest.raises(InputError, match="validate_box needs the full model"):
        validate_box(ToleranceProblem.of(J, 1.0), [0.1] * 3)
    with pytest.raises(InputError, match="give the accuracy bound C"):
        ToleranceProblem.of(J)
    with pytest.raises(InputError, match="2 output names given for 3 outputs"):
        problem = ToleranceProblem.of(J, 1.0)
        ToleranceProblem(
            np.zeros((2, 3, 3)), problem.names, problem.units, problem.nominal,
            problem.variations, problem.outputs, problem.poses, problem.accuracy,
        )  # fmt: skip
    with pytest.raises(InputError, match="weights are"):
        ToleranceProblem.of(J, Accuracy(1.0, weights=[1, 2, 3]))


def test_cost_rescaling_is_the_same_cost():
    # Property: rescaled(C).terms(Δ/C) == terms(Δ) for every cost model
    d = np.array([2e-6, 5e-6, 1e-5])
    for model, b in (("reciprocal", 1e-6), ("exponential", 1e5), ("power", 1.5)):
        cost = CostModel(model, a=(1.0, 2.0, 3.0), b=b)
        assert cost.rescaled(1e-5).terms(d / 1e-5) == pytest.approx(cost.terms(d), rel=1e-12)


def test_more_than_64_variables_keep_every_corner():
    # the vectorised enumeration packs 64 signs per key: wider poses go the per-pose way and
    # keep every cell (2 l cells, l up to ±, for rank 2; l² - l + 2 halved for rank 3)
    from mechtol.tolerancing.corners import candidate_corners_batch

    rng = np.random.default_rng(1)
    for n, l in ((2, 65), (2, 70), (3, 65), (2, 64)):
        (S,) = candidate_corners_batch(rng.standard_normal((1, n, l)))
        assert len(S) == (l if n == 2 else (l * l - l + 2) // 2)


def test_the_certificate_of_a_cost_objective():
    # the Lagrangian bound of a cost is in cost units: every model certifies its box
    J = np.random.default_rng(0).standard_normal((4, 2, 4))
    for model, b in (("reciprocal", 1e-6), ("power", 1.0), ("exponential", 1e3)):
        box = synthesize_tolerances(J, 1e-3, cost=CostModel(model, a=1.0, b=b))
        assert box.status == "optimal" and box.duality_gap <= 1e-6, model


def test_review_refusals():
    from mechtol import Chain, DHRow
    from mechtol.models import damper

    for model, a in (("power", 0.0), ("exponential", -1.0), ("reciprocal", float("nan"))):
        with pytest.raises(InputError, match="cost coefficient a"):
            CostModel(model, a=a)
    m = damper(1.0)  # a sensitivity to the parameters is not the mechanism's variables
    with pytest.raises(InputError, match="not the mechanism's design variables"):
        ToleranceProblem.of(sensitivity(m, wrt="parameters"), 0.05, mechanism=m)
    J = np.random.default_rng(0).normal(size=(2, 2, 3))
    with pytest.raises(InputError, match="unknown method 'caro-modifed'"):
        compare_methods(linear_mechanism(J, (1, 1, 1), ("absolute",) * 3), 0.1,
                        options={"caro-modifed": {"K2": 0.05}})  # fmt: skip
    with pytest.raises(InputError, match="0 variables"):
        ToleranceProblem.of(np.zeros((2, 2, 0)), 1.0)
    with pytest.raises(InputError, match=r"row 1 sets a = 0\.5, which modified DH"):
        Chain.from_mdh([DHRow(a=0.5, d=0.2), DHRow(d=1.0)])


def test_weighted_volume_uses_the_weights_as_given():
    # independent optimum: SLSQP on Σ w ln Δ over every corner of every pose (3 variables);
    # weights that are not fractions of a small denominator must not be rounded
    from scipy.optimize import minimize

    from mechtol.tolerancing.corners import all_corners

    rng = np.random.default_rng(3)
    J, w = rng.standard_normal((6, 3, 3)), np.array([1.0, 0.50033, 0.7004])
    box = synthesize_tolerances(J, 1.0, weights=w)
    S = all_corners(3)

    def margin(y):
        return 1 - np.linalg.norm(np.einsum("rl,knl->krn", S * np.exp(y), J), axis=2).ravel()

    res = minimize(lambda y: -w @ y, np.log(box.tolerances * 0.9), method="SLSQP",
                   constraints=[{"type": "ineq", "fun": margin}],
                   options={"ftol": 1e-14, "maxiter": 500})  # fmt: skip
    assert box.status == "optimal"
    assert box.tolerances == pytest.approx(np.exp(res.x), rel=2e-5)
