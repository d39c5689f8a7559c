"""The linear Monte Carlo's kernel (validation._linear_errors and the chunk loop of
monte_carlo) against a straightforward float64 computation written here from the definition
of each requirement: ``np.linalg.norm`` of ``J_k δ`` per pose (per block; ``|·|`` per row for
per-axis bounds), with nothing taken from the library but the problem's Jacobians.

Expected values never come from the code under test.  The kernel maximises squared norms and
square-roots only the maxima, in slices, with one product per output component: the reject
count must be the reference's exactly, including samples placed at 1 ± 1e-9 of the bound
(where only the float64 decision gets them right), and the values the reference's to
float64 rounding (1e-12 relative)."""

from unittest import mock

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.special import ndtr, ndtri

from mechtol import ToleranceProblem, monte_carlo
from mechtol.tolerancing import validation
from mechtol.tolerancing.accuracy import Accuracy

KINDS = ["euclidean", "weighted", "per_axis", "split"]


def _case(seed: int, kind: str, k: int, l: int):
    """Jacobians (k, n, l) and a requirement of the given kind, with the reference error
    function ``errors(dx) -> (m, k)`` written out from its definition."""
    rng = np.random.default_rng(seed)
    n = 6 if kind == "split" else int(rng.integers(1, 5))
    J = rng.normal(size=(k, n, l)) * rng.uniform(0.1, 10, size=l)  # unevenly scaled columns
    if kind == "euclidean":
        c = float(rng.uniform(0.5, 2))
        acc = c

        def errors(dx):
            return np.array([[np.linalg.norm(Jk @ x) / c for Jk in J] for x in dx])

    elif kind == "weighted":
        c, W = float(rng.uniform(0.5, 2)), rng.normal(size=(n, n))
        acc = Accuracy(c, weights=W)

        def errors(dx):
            return np.array([[np.linalg.norm(W @ (Jk @ x)) / c for Jk in J] for x in dx])

    elif kind == "per_axis":
        cs = rng.uniform(0.5, 2, size=n)
        acc = Accuracy(tuple(cs), per_axis=True)

        def errors(dx):
            return np.array([[np.max(np.abs(Jk @ x) / cs) for Jk in J] for x in dx])

    else:  # position and orientation bounded separately
        cp, co = float(rng.uniform(0.5, 2)), float(rng.uniform(0.1, 1))
        acc = Accuracy.split(cp, co)

        def errors(dx):
            return np.array([[max(np.linalg.norm(Jk[:3] @ x) / cp, np.linalg.norm(Jk[3:] @ x) / co)
                              for Jk in J] for x in dx])  # fmt: skip

    return ToleranceProblem.of(J, acc), errors


def _at_the_bound(dx, errors, rng, share=0.5):
    """Scale a share of the samples so that their worst error is 1 ± 1e-9 (the scaling's own
    rounding is ~1e-16: far inside the 1e-9)."""
    w = errors(dx).max(axis=1)
    pick = rng.random(len(dx)) < share
    target = 1 + rng.choice([-1e-9, 1e-9], size=len(dx))
    dx = dx.copy()
    dx[pick] *= (target[pick] / w[pick])[:, None]
    return dx


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), kind=st.sampled_from(KINDS), k=st.integers(1, 7),
       l=st.integers(1, 6), m=st.integers(1, 90), keep=st.integers(0, 100),
       slice_values=st.sampled_from([1, 50, 1 << 16]))  # fmt: skip
def test_kernel_is_the_norm_of_j_delta(seed, kind, k, l, m, keep, slice_values):
    """Property: the kernel's per-sample worst, pose maxima and kept rows are the reference's
    to 1e-12, the verdicts (worst > 1) exactly, for any slicing (one sample per slice, a few,
    all; a partial last slice) and any number of kept rows."""
    problem, errors = _case(seed, kind, k, l)
    rng = np.random.default_rng(seed + 1)
    dx = _at_the_bound(rng.uniform(-1, 1, size=(m, l)), errors, rng)
    E = errors(dx)
    keep = min(keep, m)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(validation, "_SLICE", slice_values)
        worst, pose_max, kept, counts = validation._linear_errors(problem, dx, keep)
        full = validation._linear_errors(problem, dx)
    assert worst.shape == (m,) and pose_max.shape == (k,) and kept.shape == (keep, k)
    np.testing.assert_array_equal(worst > 1, E.max(axis=1) > 1)
    np.testing.assert_array_equal(counts, (E > 1).sum(axis=0))  # each pose's own rejects
    # a small error from large terms that cancel is exact only to the terms' rounding
    scale = 1e-13 * _term_scale(problem, dx)
    np.testing.assert_allclose(worst, E.max(axis=1), rtol=1e-12, atol=scale.max())
    np.testing.assert_allclose(pose_max, E.max(axis=0), rtol=1e-12, atol=scale.max())
    assert np.all(np.abs(kept - E[:keep]) <= 1e-12 * E[:keep] + scale[:keep])
    assert np.all(np.abs(full - E) <= 1e-12 * E + scale)


def _term_scale(problem, dx):
    """Per sample and pose, the norm of ``|M| |δ|`` over the normalised rows: what the
    rounding of ``M δ`` is relative to (found by hypothesis: 2.4e-4 from terms near 1 came
    out 1.6e-12 apart)."""
    M = np.abs(problem.virtual)  # (k·blocks, n, l)
    T = np.linalg.norm(np.einsum("qnl,ml->mqn", M, np.abs(dx)), axis=2)
    return T.reshape(len(dx), len(problem.jacobians), -1).max(axis=2)


def _stream(seed: int, samples: int, chunk: int, d, distribution: str, level: float = 3.0):
    """The deviations ``monte_carlo`` draws for a seed, written as it documents them: chunk
    by chunk, uniform in the box, normal with σ = Δ / level, or that normal truncated."""
    gen = np.random.default_rng(seed)
    out = []
    for start in range(0, samples, chunk):
        m = min(chunk, samples - start)
        if distribution == "uniform":
            out.append(gen.uniform(-1.0, 1.0, size=(m, len(d))) * d)
        elif distribution == "truncnormal":
            p = ndtr(level)
            out.append(ndtri(gen.uniform(1.0 - p, p, size=(m, len(d)))) * (d / level))
        else:
            out.append(gen.standard_normal((m, len(d))) * (d / level))
    return np.concatenate(out)


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), kind=st.sampled_from(KINDS), k=st.integers(1, 5),
       l=st.integers(1, 5), samples=st.integers(1, 300), chunk=st.integers(1, 120),
       keep=st.integers(0, 150), sign=st.sampled_from([-1, 1]),
       distribution=st.sampled_from(["uniform", "normal", "truncnormal"]))  # fmt: skip
def test_monte_carlo_counts_and_reports_what_float64_gives(
    seed, kind, k, l, samples, chunk, keep, sign, distribution
):
    """Property: ``monte_carlo`` (the linear model) on the seeded stream reproduced here
    gives the reference's reject count exactly, its worst, its pose maxima and its first
    ``keep`` rows; the tolerances are chosen so that the worst sample sits at 1 ± 1e-9 and
    about a third of the samples are rejects."""
    problem, errors = _case(seed, kind, k, l)
    rng = np.random.default_rng(seed + 2)
    d0 = rng.uniform(0.5, 2, size=l)
    w = errors(_stream(seed, samples, chunk, d0, distribution)).max(axis=1)
    # errors are linear in the tolerances: scale them so the 2/3 quantile sits just below 1
    # (at 1 itself, a sample there is on the bound to rounding: either verdict is float64's) …
    scale = (1 - 1e-9) / np.quantile(w, 2 / 3)
    # … or, for one sample in three, the worst sample at 1 ± 1e-9
    if seed % 3 == 0:
        scale = (1 + sign * 1e-9) / w.max()
    d = d0 * scale
    E = errors(_stream(seed, samples, chunk, d, distribution))
    worst = E.max(axis=1)
    with mock.patch.object(validation, "CHUNK", chunk):
        mc = monte_carlo(problem, d, samples=samples, keep=keep, distribution=distribution,
                         rng=seed)  # fmt: skip
    rejects = int(np.sum(worst > 1))
    assert mc.reject_rate * samples == pytest.approx(rejects, abs=1e-9)
    assert mc.total == samples and mc.undefined == 0
    assert mc.max_error == pytest.approx(worst.max(), rel=1e-12)
    np.testing.assert_allclose(mc.pose_max, E.max(axis=0), rtol=1e-12, atol=0)
    np.testing.assert_allclose(mc.sample_errors, worst.astype(np.float32), rtol=2e-7, atol=0)
    assert mc.pose_errors.shape == (min(keep, samples), k)
    np.testing.assert_allclose(mc.pose_errors, E[:keep].astype(np.float32), rtol=2e-7, atol=0)


def test_boundary_samples_in_a_long_run():
    """Example: 5,000 samples in chunks of 1,000 at 40 poses, each pose's Jacobian scaled so
    that its largest error over the samples is 1 ± 1e-9: every error is at most 1 + 1e-9, the
    rejects are the samples at the top of a pose scaled up, and the count is exact."""
    rng = np.random.default_rng(7)
    k, l = 40, 6
    d = np.full(l, 1e-3)
    dx = _stream(3, 5000, 1000, d, "uniform")
    J = rng.normal(size=(k, 3, l))
    up = rng.random(k) < 0.5
    for q in range(k):
        J[q] *= (1 + (1e-9 if up[q] else -1e-9)) / np.linalg.norm(dx @ J[q].T, axis=1).max()
    E = np.linalg.norm(np.einsum("qnl,ml->mqn", J, dx), axis=2)  # (samples, poses)
    rejects = int(np.sum(E.max(axis=1) > 1))
    assert 0 < rejects <= up.sum()
    with mock.patch.object(validation, "CHUNK", 1000):
        mc = monte_carlo(ToleranceProblem.of(J, 1.0), d, samples=5000, rng=3)
    assert mc.reject_rate * 5000 == pytest.approx(rejects, abs=1e-9)
    assert mc.max_error == pytest.approx(E.max(), rel=1e-12)
    np.testing.assert_allclose(mc.pose_max, E.max(axis=0), rtol=1e-12)


def test_an_error_in_a_kernel_thread_is_raised_in_the_caller():
    """The pipeline's threads hand their exceptions back (a MemoryError in a half-chunk must
    not become a silently shorter result)."""
    job = validation._Job(lambda: 1 / 0)
    with pytest.raises(ZeroDivisionError):
        job.result()
    assert validation._Job(lambda a, b: a + b, 2, 3).result() == 5
