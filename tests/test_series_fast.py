"""The fast series (Gamma recurrences, cached weights) against the straightforward algorithm.

The reference below is the series term by term: Ruben's weights by his quadratic recurrence
(:func:`ruben_coefficients`, positive terms; the order-r recurrence first used here is off by
~1e-11 relative already for ``λ ∝ (1, 1, 0.02)``), and every Gamma factor from ``gammaincc``;
the new code must give the same bounds (to its rounding allowance).  Imhof's integral is the
independent check.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.special import gammaincc
from scipy.stats import chi2

from mechtol.tolerancing.statistical import series
from mechtol.tolerancing.statistical.rate import block_rates
from mechtol.tolerancing.statistical.series import (
    CHUNK,
    ROUNDING,
    chi2_mixture_stoploss,
    chi2_mixture_tail,
    ruben_coefficients,
)


def _reference(lam, X, stoploss, rtol, atol):
    """Partial sums and remainder of Ruben's series, term by term (β = min λ, no small λ)."""
    P, r = lam.shape
    beta = lam.min(axis=1)
    m = np.full(P, r)
    W = np.zeros((P, 0))  # c_0 … of every pose, recomputed twice as long when too short
    full = lam.sum(axis=1) if stoploss else np.ones(P)
    z = X / (2 * beta[:, None])
    total, mass = np.zeros(X.shape), np.zeros(P)
    live = np.ones(P, bool)
    k = 0
    while live.any():
        for _ in range(CHUNK):  # stopping is decided per block, as in the series
            if k >= W.shape[1]:
                W = np.array([ruben_coefficients(row, 2 * k + CHUNK) for row in lam])
            c, s = W[:, k], m / 2 + k
            if stoploss:
                g = 2 * beta[:, None] * (s[:, None] * gammaincc(s[:, None] + 1, z)
                                         - z * gammaincc(s[:, None], z))  # fmt: skip
                w = 2 * beta * s
            else:
                g, w = gammaincc(s[:, None], z), 1.0
            total[live] += (c[:, None] * np.clip(g, 0.0, None))[live]
            mass[live] += (c * w)[live]
            k += 1
        rem = np.maximum(full - mass, 0.0)
        live &= rem > np.maximum(rtol * total.min(axis=1), (atol + ROUNDING * k) * full)
    return total, np.maximum(full - mass, 0.0) + ROUNDING * k * full, k


def _close(new, ref, floor):
    """Equal to 1e-11 relative, or within the absolute allowance ``floor`` (a remainder at the
    rounding floor is noise in either computation)."""
    return np.all(np.abs(new - ref) <= 1e-11 * np.abs(ref) + floor)


weights = st.lists(st.floats(0.02, 1.0), min_size=1, max_size=4)  # ratios ≥ 1/50: short series


@settings(max_examples=25, deadline=None)
@given(w=weights, scale=st.floats(0.01, 0.2), tail=st.floats(-9.0, -2.0))
def test_tail_bounds_equal_the_term_by_term_series(w, scale, tail):
    """Property: the lower and upper bounds are the straightforward series' (widened by at most
    the Gamma recurrences' SLACK), at a threshold with a tail of 1e-9 … 1e-2."""
    lam = np.array([w]) * scale
    x = float(lam.max() * chi2.isf(10.0**tail, len(w)))
    lo, hi = chi2_mixture_tail(lam, x)
    total, err, k = _reference(lam, np.array([[x]]), False, 1e-4, 1e-13)
    # the straightforward series' partial sum, or — when it stopped at its rounding floor,
    # which the fast series' own allowance may pass by a block — more of the same series:
    # never less, never above what the reference's remainder allows
    assert total[0, 0] * (1 - 1e-11) <= lo[0] <= (total[0, 0] + err[0]) * (1 + 1e-15)
    assert _close(lo, total[:, 0], 0.0) or err[0] <= 4 * ROUNDING * k
    assert _close(hi, total[:, 0] + err, 4 * ROUNDING * k)


@settings(max_examples=15, deadline=None)
@given(w=weights, scale=st.floats(0.01, 0.2))
def test_stoploss_bounds_equal_the_term_by_term_series(w, scale):
    """Property: the stop-loss bound at the rate's grid of thresholds (and t = 0) is the
    straightforward series'."""
    from mechtol.tolerancing.statistical.rate import STOPLOSS_GRID

    lam = np.array([w]) * scale
    u = np.append(np.clip(lam.max() * STOPLOSS_GRID, 1e-300, 1.0), 1.0)
    T = (1.0 - u)[None, :]
    got = chi2_mixture_stoploss(lam, T)
    total, err, k = _reference(lam, T, True, 1e-4, 1e-16)
    floor = 4 * ROUNDING * k * lam.sum()
    assert np.all(got >= total + err[:, None] - floor)
    assert _close(got, total + err[:, None], floor)


@pytest.mark.parametrize(
    "lam", [[0.05, 0.03, 0.01], [0.04, 0.004, 0.0004], [0.02, 0.02, 0.001, 1e-3]]
)
def test_tail_interval_contains_the_quadratic_recurrence_interval(lam):
    """Independent computation: Ruben's quadratic recurrence (positive terms, no cancellation)
    with 6,000 terms brackets the tail to ~1e-14; that bracket meets the interval (tails 1e-3
    and 1e-5, eigenvalue ratios to 1/100)."""
    lam = np.array(lam)
    c = ruben_coefficients(lam, 6000)
    s = len(lam) / 2 + np.arange(len(c))
    for tail in (1e-3, 1e-5):
        x = float(lam.max() * chi2.isf(tail, 1) * 0.9)
        below = float(np.sum(c * gammaincc(s, x / (2 * lam.min()))))
        above = below + max(1.0 - c.sum(), 0.0) + 1e-14
        lo, hi = chi2_mixture_tail(lam, x)
        assert above - below < 1e-12 * below + 1e-13
        assert lo[0] <= above and below <= hi[0]
        assert hi[0] - lo[0] <= 1e-4 * lo[0]


def test_cached_weights_give_identical_bounds():
    """The weights kept between calls change nothing: a cold and a warm call agree bit for bit,
    also at thresholds that need more terms than the first call computed."""
    rng = np.random.default_rng(5)
    lam = rng.uniform(0.002, 0.05, (4, 3))
    T = 1.0 - lam.max(axis=1, keepdims=True) * np.array([[0.5, 2.0]])
    for x in (1.0, 2.0, 0.5):
        series.clear_cache()
        cold = chi2_mixture_tail(lam, x), chi2_mixture_stoploss(lam, T * x)
        warm = chi2_mixture_tail(lam, x), chi2_mixture_stoploss(lam, T * x)
        np.testing.assert_array_equal(cold[0][0], warm[0][0])
        np.testing.assert_array_equal(cold[0][1], warm[0][1])
        np.testing.assert_array_equal(cold[1], warm[1])
    # the warm store now reaches further than a cold call at x = 0.5 needs: still identical
    series.clear_cache()
    again = chi2_mixture_tail(lam, 0.5)
    np.testing.assert_array_equal(again[1], warm[0][1])
    # a store shorter than a call needs: its blocks, then the recurrence resumed from its state
    lam = rng.uniform(0.0005, 0.05, (4, 3))
    lam[:, 0] = 0.05  # every form in the series at both thresholds (the same store)
    series.clear_cache()
    cold = chi2_mixture_tail(lam, 1.0)
    series.clear_cache()
    chi2_mixture_tail(lam, 0.3)  # stores 256 terms of two forms that need more at 1.0
    resumed = chi2_mixture_tail(lam, 1.0)
    np.testing.assert_array_equal(cold[0], resumed[0])
    np.testing.assert_array_equal(cold[1], resumed[1])


def test_gamma_block_matches_term_by_term():
    """The recurrences reproduce gammaincc (tail factors) to 1e-12 relative where they
    are not negligible, across the regimes (z below, near and above the shapes; underflow)."""
    for s0 in (0.5, 2.0, 150.0, 1000.5):
        for z in (0.0, 0.3, 5.0, 80.0, 900.0, 3000.0):
            got = series._gamma_block(np.array([s0]), np.array([[z]]), CHUNK, False)[0, 0]
            ref = gammaincc(s0 + np.arange(CHUNK), z)
            big = ref > 1e-250
            np.testing.assert_allclose(got[big], ref[big], rtol=1e-12)
            assert np.all(got[~big] <= 1e-250)


def test_stoploss_below_zero_threshold_is_the_mean_shift():
    """Closed form: E (Q - t)₊ = E Q - t for t ≤ 0 (it was NaN when a small eigenvalue moved
    the threshold below 0)."""
    lam = np.array([[0.05, 0.02, 1e-6]])
    got = chi2_mixture_stoploss(lam, [[0.0, -0.1]])[0]
    ref = lam.sum() - np.array([0.0, -0.1])
    assert np.all(np.isfinite(got))
    # the small eigenvalue moves the threshold down by u = 1e-6 χ²₁ quantile at 1e-12 (5e-5)
    assert np.all(ref <= got) and np.all(got <= ref + 1e-4)


def test_block_rates_scale_is_the_scaled_weights():
    """block_rates(λ, kind, s) evaluates s λ (thresholds divided by s instead)."""
    rng = np.random.default_rng(2)
    lam = rng.uniform(0.1, 1.0, (5, 3))
    s = rng.uniform(0.8, 1.2, 5) / (lam.max(axis=1) * chi2.isf(1e-3, 1))  # rates ~ 1e-3
    for kind in ("normal", "uniform"):
        a = block_rates(lam, kind, s)
        b = block_rates(lam * s[:, None], kind)
        np.testing.assert_allclose(a[0], b[0], rtol=1e-9)
        np.testing.assert_allclose(a[1], b[1], rtol=1e-9)
    zero = block_rates(lam, "uniform", 0.0)[1]
    assert np.all(zero == 0.0)


def _fft_weights(lam, K):
    """Ruben's weights ``c_0 … c_{K-1}`` as the product of the r series of
    ``(1 - a_i z)^{-1/2}`` (coefficients ``binom(2n, n) (a_i/4)^n``, all positive), by FFT
    convolution: independent of the recurrences, ~1e-15 absolute in the sum of all K."""
    a = 1.0 - lam.min() / lam
    n = np.arange(K)
    half = np.concatenate([[1.0], np.cumprod((n[1:] - 0.5) / n[1:])])  # binom(2n, n) / 4^n
    c = np.zeros(2 * K)
    c[0] = 1.0
    for ai in a:
        c = np.fft.irfft(np.fft.rfft(c, 2 * K) * np.fft.rfft(half * ai**n, 2 * K), 2 * K)
        c[K:] = 0.0
    return c[:K] * np.prod(np.sqrt(lam.min() / lam))


def _fft_bracket(lam, x, K, slack=1e-12):
    """Bounds on ``P(Σ λ_i Z_i² > x)`` from :func:`_fft_weights`: the partial sum and the
    partial sum plus the remainder, moved out by ``slack`` (the FFT's rounding, with margin)."""
    c = _fft_weights(lam, K)
    below = float(np.sum(c * gammaincc(len(lam) / 2 + np.arange(K), x / (2 * lam.min()))))
    return below - slack, below + max(1.0 - c.sum(), 0.0) + slack


def test_six_clustered_weights_with_a_small_one_are_bracketed():
    """Independent computation: the FFT product of the weights brackets the tail; the interval
    must meet that bracket (the order-r recurrence put the upper bound ~5 % below it)."""
    lam = np.array([0.05, 0.039, 0.030, 0.026, 0.025, 0.05 / 300])
    x = float(lam.max() * chi2.isf(1e-4, 1))
    below, above = _fft_bracket(lam, x, 1 << 14, 1e-10)
    lo, hi = chi2_mixture_tail(lam, x)
    assert lo[0] <= above and below <= hi[0]


def test_the_reported_clustered_case_is_bracketed():
    """The report's case: five weights within 25 % of each other over one 1000 times smaller;
    the order-r recurrence gave an upper bound of 8e-12 for a tail of 4.4e-3."""
    lam = np.array([0.05, 0.0471, 0.0439, 0.0415, 0.0381, 5e-5])
    x = 0.756835
    below, above = _fft_bracket(lam, x, 1 << 16)
    lo, hi = chi2_mixture_tail(lam, x)
    assert lo[0] <= above and below <= hi[0]
    assert 4e-3 < lo[0] and hi[0] - lo[0] <= 1e-4 * lo[0]
    # too few terms allowed (kmax): a wider interval, still around the tail
    for kmax in (CHUNK, 8 * CHUNK):
        lo, hi = chi2_mixture_tail(lam, x, kmax=kmax)
        assert lo[0] <= above and below <= hi[0] and hi[0] - lo[0] > 0.1


@settings(max_examples=30, deadline=None)
@given(
    r=st.integers(4, 8),
    small=st.integers(1, 2),
    width=st.floats(0.0, 0.3),
    spread=st.floats(10.0, 1000.0),
    seed=st.integers(0, 2**32 - 1),
    tail=st.floats(-6.0, -2.0),
)
def test_clustered_weights_over_small_ones_are_bracketed(r, small, width, spread, seed, tail):
    """Property: ``r - small`` weights clustered within ``width`` of the largest and ``small``
    ones ``spread`` (10 … 1000) times smaller (the order-r recurrence's worst case): the tail
    interval meets the FFT product's bracket and is about 1e-4 (rtol) wide, and the
    stop-loss bound is above the FFT product's lower bracket."""
    rng = np.random.default_rng(seed)
    top = 0.05
    big = top * (1.0 - width * rng.uniform(0.0, 1.0, r - small))
    big[0] = top
    low = top / spread * rng.uniform(1.0, 1.5, small)
    lam = np.concatenate([big, low])
    x = float(top * chi2.isf(10.0**tail, 1))
    K = 1 << 17 if spread > 300 else 1 << 15
    below, above = _fft_bracket(lam, x, K)
    lo, hi = chi2_mixture_tail(lam, x)
    assert lo[0] <= above and below <= hi[0]
    # the series stops at a remainder of rtol = 1e-4 of its sum; the rounding allowances and
    # the small eigenvalues' bound add a little to that
    assert hi[0] - lo[0] <= 2e-4 * lo[0] + 1e-12
    # the stop-loss E (Q - x)₊ = Σ c_k 2β F_k (F: E (Gamma - z)₊ of the shape), a lower bracket
    c = _fft_weights(lam, K)
    s, z, beta = r / 2 + np.arange(K), x / (2 * lam.min()), lam.min()
    F = np.clip(s * gammaincc(s + 1, z) - z * gammaincc(s, z), 0.0, None)
    sl_below = float(np.sum(c * 2 * beta * F)) * (1 - 1e-9) - 1e-12
    sl = chi2_mixture_stoploss(lam[None], [[x]])[0, 0]
    assert sl_below <= sl <= sl_below * (1 + 2e-4) + 1e-12


def test_the_cache_keeps_its_byte_count_and_budget(monkeypatch):
    """The running byte count (it replaced a sum over every store at each insertion, which
    made a statistical synthesis quadratic in its evaluations) is the stores' total after
    insertions, growth and eviction, and the cache stays within its budget."""
    monkeypatch.setattr(series, "CACHE_BYTES", 400_000)
    series.clear_cache()
    rng = np.random.default_rng(2)
    for _ in range(60):
        lam = rng.uniform(0.0005, 0.05, (int(rng.integers(1, 6)), int(rng.integers(1, 5))))
        for x in (2.0, 0.5, 0.05):  # smaller thresholds need more terms: the stores grow
            chi2_mixture_tail(lam, x)
    total = sum(st.nbytes for st in series._CACHE.values())
    assert series._BYTES[0] == total
    assert total <= series.CACHE_BYTES + max(st.nbytes for st in series._CACHE.values())
    assert all(st.counted for st in series._CACHE.values())
    series.clear_cache()
    assert series._BYTES[0] == 0
