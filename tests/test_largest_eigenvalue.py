"""The closed-form largest eigenvalue of the cheap zonotope radius (certification/bounds.py):
an upper bound, checked exactly in rational arithmetic, and within 1e-6 of LAPACK's."""

from fractions import Fraction

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from mechtol.certification.bounds import _largest_eigenvalue


def _above(lam: float, S: np.ndarray) -> bool:
    """Whether ``lam I − S`` is positive semidefinite, exactly (the rounded floats as given):
    all principal minors ≥ 0."""
    a = [[(Fraction(lam) if i == j else 0) - Fraction(S[i][j]) for j in range(3)]
         for i in range(3)]  # fmt: skip

    def minor(rows):
        if len(rows) == 1:
            return a[rows[0]][rows[0]]
        if len(rows) == 2:
            i, j = rows
            return a[i][i] * a[j][j] - a[i][j] * a[j][i]
        return (a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
                - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
                + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]))  # fmt: skip

    subsets = [(0,), (1,), (2,), (0, 1), (0, 2), (1, 2), (0, 1, 2)]
    return all(minor(list(r)) >= 0 for r in subsets)


# spectra where the closed form loses most: the two largest meeting, all three, rank one
spectra = st.one_of(
    st.tuples(st.floats(0, 1), st.floats(0, 1), st.floats(0, 1)),
    st.tuples(st.just(1.0), st.floats(-16, -1).map(lambda e: 1 - 10**e), st.floats(0, 1)),
    st.tuples(st.just(2.0), st.floats(-16, -6).map(lambda e: 2 - 10**e),
              st.floats(-16, -6).map(lambda e: 2 + 10**e)),
    st.tuples(st.just(1.0), st.floats(-16, -1).map(lambda e: 10**e), st.just(0.0)),
)


@settings(max_examples=300, deadline=None)
@given(spectra, st.integers(0, 2**32 - 1), st.floats(-8, 8))
def test_the_closed_form_is_above_the_largest_eigenvalue(spectrum, seed, scale):
    Q, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    S = 10.0**scale * (Q * np.asarray(spectrum)) @ Q.T
    S = (S + S.T) / 2  # symmetric to the bit, as S is read from its upper triangle
    up = float(_largest_eigenvalue(S[None])[0])
    top = float(np.linalg.eigvalsh(S)[-1])
    assert _above(up, S)
    assert up <= top * (1 + 1e-6) + 1e-15 * np.abs(S).max() + 1e-300


def test_the_scale_neither_overflows_nor_underflows():
    for top in (1.7e308, 2.0**1023, 1e-300, 2e-313):
        S = np.diag([top, top / 3, 0.0])
        up = float(_largest_eigenvalue(S[None])[0])
        assert np.isfinite(up) and top <= up <= top * (1 + 1e-6) + 1e-320
