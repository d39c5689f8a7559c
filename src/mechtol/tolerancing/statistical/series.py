"""The tail of a weighted sum of χ²₁ variables, ``P(Σ λ_i Z_i² > x)``, with certified bounds.

Ruben's (1962) expansion writes ``Q = Σ λ_i Z_i²`` (λ_i ≥ β > 0) as a mixture of scaled χ²
variables with non-negative weights,

    P(Q > x) = Σ_k c_k P(χ²_{m+2k} > x/β),   Σ_k c_k = 1,   c_k ≥ 0,

whose generating function is ``G(z) = Π_i (β/λ_i)^{1/2} (1 - a_i z)^{-1/2}``, ``a_i = 1 - β/λ_i``.
Every term is ≤ c_k, so after K terms the tail lies in ``[T_K, T_K + (1 - Σ_{k<K} c_k)]``: an
interval, not an estimate.  The coefficients come from Ruben's quadratic recurrence with its
sums kept per eigenvalue (:class:`_Series`): ``O(r)`` per term, vectorised over poses, and every
operation on positive numbers, so each ``c_k`` is within :func:`weight_error` (``γ_{3r+k(r+4)}``)
relative of the exact weight, which widens both bounds and the remainder.  (The order-``r``
recurrence of the ODE ``D G' = N G``, ``D = Π (1 - a_i z)``, first used here, has coefficients
of alternating signs: for clustered eigenvalues over a small one it lost every digit.)
:func:`ruben_coefficients` is the quadratic recurrence as Ruben wrote it, kept as a check of the
tests.  Farebrother (1984, Applied Statistics algorithm AS 204) is the classical implementation
of the same series.

Eigenvalues below ``FLOOR`` × λmax would need ~20 λmax/λ_min terms; they are bounded instead:
``Q_s = Σ_small λ_i Z_i² ≤ ε χ²_s``, ``P(Q > x) ≤ P(Q_b > x - u) + P(ε χ²_s > u)`` with ``u`` chosen
so the second term is below 1e-6 of the tail, and ``P(Q > x) ≥ P(Q_b > x)``.

Cost.  The Gamma factors ``Q(m/2 + k, x/2β)`` of a block of terms come from two library values
and recurrences of positive terms (:func:`_gamma_block`; their rounding, :data:`SLACK`
relative, widens both bounds).  The mixture weights depend on the weights' shape alone and are
kept between calls (:class:`_Store`, at most :data:`CACHE_BYTES`): the syntheses' scale searches
evaluate the same eigenvalues at many thresholds (:func:`~.rate.block_rates` divides the
thresholds by its ``scale``, so the weights stay the same bit for bit).
"""

from __future__ import annotations

import threading
from collections import OrderedDict

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import chdtrc, chdtri, gammaincc, gammaln, xlogy

try:  # x^a e^{-x} / Γ(a), as computed inside gammaincc (scipy's cephes igam_fac)
    from scipy.special._ufuncs import _igam_fac
except ImportError:  # pragma: no cover - a scipy without it: the logarithmic form
    _igam_fac = None

__all__ = [
    "FLOOR",
    "chi2_mixture_stoploss",
    "chi2_mixture_tail",
    "ruben_coefficients",
    "weight_error",
]

FLOOR = 1e-3  # eigenvalues below FLOOR λmax are bounded, not expanded
CHUNK = 128  # terms per block of the series
ROUNDING = 8 * np.finfo(float).eps  # absolute rounding allowance per term
# relative rounding of a block's Gamma recurrences (γ_{4 CHUNK}, with margin): _gamma_block
SLACK = (4 * CHUNK + 4) * np.finfo(float).eps
TINY = 1e-280  # a block whose first Gamma step is below this is evaluated term by term
GROUP = 1 << 18  # most values per temporary array (Gamma factors, recurrence products)
CACHE_BYTES = 64 << 20  # weights kept between calls (least recently used forms dropped)


def _chi2_sf(x, k):
    """``scipy.stats.chi2.sf`` without the distribution machinery (the same ``chdtrc``)."""
    return chdtrc(k, x)


def _chi2_isf(p, k):
    """``scipy.stats.chi2.isf`` without the distribution machinery (the same ``chdtri``)."""
    return chdtri(k, p)


def ruben_coefficients(lam: ArrayLike, terms: int) -> NDArray[np.float64]:
    """Ruben's mixture weights ``c_0 … c_{terms-1}`` of one weight vector, by the quadratic
    recurrence ``c_k = (1/2k) Σ_{j<k} g_{k-j} c_j``, ``g_n = Σ_i a_i^n`` (β = min λ).

    Examples
    --------
    >>> ruben_coefficients([1.0, 1.0], 3).tolist()   # equal weights: Q = χ²₂ exactly
    [1.0, 0.0, 0.0]
    """
    lam = np.asarray(lam, dtype=float)
    beta = lam.min()
    a = 1.0 - beta / lam
    g = np.array([np.sum(a**n) for n in range(terms)])
    c = np.zeros(terms)
    c[0] = np.prod(np.sqrt(beta / lam))
    for k in range(1, terms):
        c[k] = np.dot(g[k:0:-1], c[:k]) / (2 * k)
    return c


U = np.finfo(float).eps / 2  # unit roundoff 2^-53


def weight_error(k, r):
    """A bound on the relative rounding error of the computed weight ``c_k`` of ``r`` kept
    eigenvalues (every ``c_j``, ``j ≤ k``): ``γ_n = n u / (1 - n u)`` with ``n = 3r + k (r + 4)``
    (:class:`_Series`), rounded up (``1.01 n u ≥ γ_n`` while ``n u ≤ 1/101``; beyond, 1).

    Examples
    --------
    >>> float(weight_error(0, 1)) < 1e-15, float(weight_error(100_000, 6)) < 2e-10
    (True, True)
    """
    nu = (3.0 * np.asarray(r) + np.asarray(k) * (np.asarray(r) + 4.0)) * U
    return np.where(nu <= 1 / 101, 1.01 * nu, 1.0)


class _Store:
    """The weights ``c_0 … c_done`` of one set of forms (``coef[i, j] = c_j``) and the
    recurrence's state ``h_{·, done}`` (``state[i]``), kept between calls: the syntheses
    evaluate the same eigenvalues at many thresholds (regula falsi on a scale)."""

    __slots__ = ("coef", "counted", "done", "state")

    def __init__(self, c0: NDArray, r: int):
        self.coef = np.zeros((len(c0), 1 + 2 * CHUNK))
        self.coef[:, 0] = c0
        self.state = np.repeat(c0[:, None], r, axis=1)  # h_{i,0} = c_0
        self.done = np.zeros(len(c0), dtype=np.int64)
        self.counted = False  # in _CACHE and in _BYTES

    @property
    def nbytes(self) -> int:
        return self.coef.nbytes + self.state.nbytes


_CACHE: OrderedDict[bytes, _Store] = OrderedDict()  # least recently used first
_LOCK = threading.Lock()
_BYTES = [0]  # of the stores in _CACHE, kept up to date (summing them each time was O(n²))


def _cached(a: NDArray, c0: NDArray) -> _Store | None:
    """The store of the forms with ``a_i`` (P, r) and ``c_0`` (bit for bit: the recurrence is a
    function of these alone), made on first use; None when too large to keep."""
    P, r = a.shape
    if 8 * P * (1 + r + 2 * CHUNK) > CACHE_BYTES // 8:
        return None
    key = np.int64(r).tobytes() + a.tobytes() + c0.tobytes()
    with _LOCK:
        store = _CACHE.get(key)
        if store is None:
            store = _CACHE[key] = _Store(c0, r)
            store.counted = True
            _BYTES[0] += store.nbytes
            _trim(store)
        _CACHE.move_to_end(key)
    return store


def _trim(keep: _Store) -> None:
    """Drop the least recently used stores until the cache fits (``_LOCK`` held)."""
    if _BYTES[0] <= CACHE_BYTES:
        return
    for key in list(_CACHE):
        if _BYTES[0] <= CACHE_BYTES:
            break
        if _CACHE[key] is not keep:
            gone = _CACHE.pop(key)
            gone.counted = False
            _BYTES[0] -= gone.nbytes


def clear_cache() -> None:
    """Forget the weights kept between calls."""
    with _LOCK:
        for st in _CACHE.values():
            st.counted = False
        _CACHE.clear()
        _BYTES[0] = 0


class _Series:
    """Ruben's weights of many poses, block by block, by a recurrence of positive terms.

    Ruben's quadratic recurrence ``c_k = (1/k) Σ_{j<k} G_{k-j} c_j``, ``G_n = ½ Σ_i a_i^n``,
    has a geometric kernel, so its sums are kept per eigenvalue:
    ``h_{i,k} = Σ_{j≤k} a_i^{k-j} c_j`` gives

        c_k = Σ_i a_i h_{i,k-1} / (2k),     h_{i,k} = a_i h_{i,k-1} + c_k,     h_{i,0} = c_0,

    ``O(r)`` per term like the order-``r`` recurrence of ``D G' = N G`` (whose coefficients
    alternate in sign: unstable for clustered eigenvalues), but with no subtraction at all.

    Rounding (u = 2^-53, ``θ_n`` a factor within ``γ_n = nu/(1-nu)`` of 1, ``(1+θ_a)(1+θ_b) =
    1+θ_{a+b}``; a sum of positive terms each off by ``θ_n`` is the exact sum off by ``θ_n``).
    ``a_i = fl(fl(λ_i - β)/λ_i)`` is ``a_i (1+θ_2)``; ``c_0 = Π fl(sqrt(fl(β/λ_i)))`` is
    ``c_0 (1+θ_{3r})``.  A step forms ``p_i = fl(a_i h_{i,k-1})``, ``c_k = fl(fl(Σ_i p_i)/2k)``
    and ``h_{i,k} = fl(p_i + c_k)``, so ``c_j`` enters ``h_{i,k}`` as ``a_i^{k-j} c_j (1 +
    θ_{4(k-j)+1})`` and ``c_k`` as ``Σ_{i,j<k} a_i^{k-j} c_j (1+θ_{4(k-1-j)+r+4}) / 2k``.  By
    induction ``c_k`` is exact up to ``θ_{n_k}``, ``n_k = max_j (n_j + 4(k-1-j)) + r + 4 =
    3r + k(r+4)`` (:func:`weight_error`).  Underflow (weights below ~1e-300) is absolute and far
    below the per-term allowance :data:`ROUNDING`.  Blocks already computed for the same forms
    (the same ``a`` and ``c_0``, bit for bit) are taken from the cache."""

    def __init__(self, lam: NDArray, beta: NDArray, cache: bool = True):
        P, r = lam.shape
        safe = np.where(lam > 0, lam, 1.0)
        self.a = np.where(lam > 0, np.clip((lam - beta[:, None]) / safe, 0.0, None), 0.0)
        self.r = r
        c0 = np.prod(np.where(lam > 0, np.sqrt(beta[:, None] / safe), 1.0), axis=1)
        self.c = c0.copy()  # c_k
        self.h = np.repeat(c0[:, None], r, axis=1)  # h_{·,k}; stale where read from the store
        self.fresh = np.ones(P, bool)
        self.k = 0
        self.store = _cached(self.a, c0) if cache else None

    def block(self, rows: NDArray, size: int) -> NDArray:
        """The weights ``c_k … c_{k+size-1}`` of the poses ``rows``: (P_active, size)."""
        k, st = self.k, self.store
        out = np.empty((len(rows), size))
        need = np.ones(len(rows), bool)
        if st is not None:
            with _LOCK:
                have = st.done[rows] >= k + size
                if have.any():
                    kept = rows[have]
                    out[have] = st.coef[kept, k : k + size]
                    self.c[kept] = st.coef[kept, k + size]
                    self.fresh[kept] = False
                need = ~have
                stale = rows[need & ~self.fresh[rows]]
                if stale.size:  # read from the store up to c_k: its state is h_{·,k}
                    if np.any(st.done[stale] != k):  # pragma: no cover - blocks are CHUNK long
                        raise RuntimeError("series store out of step")
                    self.h[stale] = st.state[stale]
                    self.c[stale] = st.coef[stale, k]
                    self.fresh[stale] = True
        if need.any():
            new = rows[need]
            C, H = self._recur(new, size)  # c_k … c_{k+size}, h_{·,k+size}
            out[need] = C[:, :size]
            self.c[new] = C[:, size]
            self.h[new] = H
            if st is not None:
                self._keep(new, C[:, 1:], H)
        return out

    def _recur(self, rows: NDArray, size: int) -> tuple[NDArray, NDArray]:
        """``c_k … c_{k+size}`` of ``rows`` (p, size + 1) and ``h_{·,k+size}`` (p, r)."""
        p = len(rows)
        A = self.a[rows].T.copy()  # (r, p)
        h = self.h[rows].T.copy()
        C = np.empty((size + 1, p))
        C[0] = self.c[rows]
        buf = np.empty_like(h)
        mul, red, div, add = np.multiply, np.add.reduce, np.divide, np.add
        for i, den in zip(range(1, size + 1), (2.0 * (self.k + np.arange(1, size + 1))).tolist()):
            mul(A, h, out=buf)  # p_i = a_i h_{i,k-1}
            red(buf, axis=0, out=C[i])
            div(C[i], den, out=C[i])  # c_k = Σ p_i / 2k
            add(buf, C[i], out=h)  # h_{i,k} = p_i + c_k
        return C.T, h.T

    def _keep(self, rows: NDArray, new: NDArray, state: NDArray) -> None:
        """Store ``c_{k+1} … c_{k+size}`` and ``h_{·,k+size}`` of the rows whose store ends at
        ``c_k``."""
        st, k, size = self.store, self.k, new.shape[1]
        with _LOCK:
            ok = st.done[rows] == k
            if not ok.any():
                return
            cols = k + size + 1
            if st.coef.shape[1] < cols:
                grown = max(cols, 2 * st.coef.shape[1])
                if 8 * len(st.coef) * grown > CACHE_BYTES // 2:
                    return  # too large to keep: later blocks are recomputed
                coef = np.zeros((len(st.coef), grown))
                coef[:, : st.coef.shape[1]] = st.coef
                if st.counted:  # not dropped from the cache since
                    _BYTES[0] += coef.nbytes - st.coef.nbytes
                st.coef = coef
                _trim(st)
            st.coef[rows[ok], k + 1 : k + size + 1] = new[ok]
            st.state[rows[ok]] = state[ok]
            st.done[rows[ok]] = k + size

    def advance(self, size: int) -> None:
        self.k += size


def _split(lam: NDArray) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Kept eigenvalues (small ones zeroed), their count, β, and the small ones' max ε and count."""
    lam = np.clip(np.asarray(lam, dtype=float), 0.0, None)
    top = lam.max(axis=1)
    small = lam < FLOOR * top[:, None]
    kept = np.where(small, 0.0, lam)
    m = (~small).sum(axis=1)
    beta = np.where(kept > 0, kept, np.inf).min(axis=1)
    beta = np.where(np.isfinite(beta), beta, 1.0)
    eps = np.where(small, lam, 0.0).max(axis=1)
    return kept, m, beta, eps


def _pmf(s: NDArray, z: NDArray) -> NDArray:
    """``z^s e^{-z} / Γ(s + 1)``, the step ``Q(s + 1, z) - Q(s, z)`` (``s > 0``, ``z ≥ 0``)."""
    if _igam_fac is not None:  # the prefactor gammaincc itself uses (Lanczos, log1pmx)
        return _igam_fac(s, z) / s
    return np.exp(xlogy(s, z) - z - gammaln(s + 1.0))  # pragma: no cover


def _gamma_direct(shape: NDArray, z: NDArray, stoploss: bool) -> NDArray:
    """The Gamma factors of the terms one by one: ``Q(s, z)``, or ``F(s) = s Q(s+1, z) - z Q(s, z)``
    (``E (X - z)₊`` of ``X ~ Gamma(s)``; ``Q = 1`` for ``z ≤ 0``, where ``F = s - z``)."""
    zq = np.maximum(z, 0.0)
    if stoploss:
        return np.clip(shape * gammaincc(shape + 1, zq) - z * gammaincc(shape, zq), 0.0, None)
    return gammaincc(shape, zq)


def _gamma_block(s0: NDArray, z: NDArray, n: int, stoploss: bool) -> NDArray:
    """:func:`_gamma_direct` at the shapes ``s0 + i``, ``i < n``: (p, g, n) from ``s0`` (p,)
    and ``z`` (p, g).

    Two library values per (pose, threshold) and block, the rest by recurrences of positive
    terms: ``Q(s+1) = Q(s) + p_s`` with ``p_{s+1} = p_s z / (s+1)``, and ``F(s+1) = F(s) +
    Q(s+1)`` (``F(s) - F(s-1) = s p_s + Q(s) - z p_{s-1} = Q(s)``).  In floating point (all
    terms ≥ 0, sequential cumulative products and sums) each value is within ``γ_{4n}`` relative
    of the same sums over the library's anchors: :data:`SLACK`.  An anchor ``p_{s0}`` below
    :data:`TINY` (underflow ahead) sends its row to the term-by-term evaluation."""
    zq = np.maximum(z, 0.0)
    s = s0[:, None]
    q0 = gammaincc(s, zq)
    T = np.empty((*z.shape, n))
    T[..., 0] = q0
    if n > 1:
        step = _pmf(s, zq)
        T[..., 1] = step
        T[..., 2:] = zq[..., None] / (s[..., None] + np.arange(1.0, n - 1))  # z / (s + l + 1)
        np.multiply.accumulate(T[..., 1:], axis=-1, out=T[..., 1:])  # p_{s0} … p_{s0+n-2}
    else:
        step = np.ones_like(q0)
    np.add.accumulate(T, axis=-1, out=T)  # Q(s0) … Q(s0+n-1)
    if stoploss:
        T[..., 0] = np.maximum(s * gammaincc(s + 1, zq) - z * q0, 0.0)  # F(s0), as term by term
        np.add.accumulate(T, axis=-1, out=T)  # F(s0 + i) = F(s0) + Q(s0+1) + … + Q(s0+i)
    bad = ~(step >= TINY) & (zq > 0)  # an underflowing (or not finite) anchor
    if bad.any():
        pi, gi = np.nonzero(bad)
        shape = s0[pi, None] + np.arange(n)
        T[pi, gi] = _gamma_direct(shape, z[pi, gi, None], stoploss)
    return T


def _run(lam, m, beta, X, stoploss: bool, rtol, atol, kmax):
    """Lower and upper partial sums of the series at thresholds ``X`` (P, q) and the remainder.

    The partial sums are ``Σ_k c_k G_k`` with ``G_k`` the Gamma factors of :func:`_gamma_block`,
    moved down and up by their recurrences' rounding (:data:`SLACK`) and by the weights'
    (:func:`weight_error` of the last term, plus ``γ_{K+4}`` for the products and the sum of
    ``K`` positive terms in any order).  The remainder ``full - Σ_k c_k w_k`` is bounded above
    with the computed partial sum moved down by the same factor (and ``full`` up by
    ``γ_r``): the weights' rounding cannot make the remainder look smaller than it is."""
    P, q = X.shape
    r = lam.shape[1]
    series = _Series(lam, beta)
    total = np.zeros((P, q))
    mass = np.zeros(P)  # Σ c_k (tail) or Σ c_k 2β a_k (stop-loss)
    full = lam.sum(axis=1) * (1 + 1.01 * r * U) if stoploss else np.ones(P)
    used = np.zeros(P, dtype=np.int64)  # terms summed per pose
    z = X / (2.0 * beta[:, None])
    active = np.arange(P)
    rem = full.copy()

    def error(k):  # relative error of the partial sums of k terms (weights, products, sums)
        return weight_error(k, r) + 1.01 * (k + 8) * U

    while active.size and series.k < kmax:
        c = series.block(active, CHUNK)
        s0 = m[active] / 2.0 + series.k  # Gamma shapes of the block: s0 + 0 … s0 + CHUNK-1
        group = max(1, min(q, GROUP // (len(active) * CHUNK)))  # thresholds per array
        for j in range(0, q, group):
            val = _gamma_block(s0, z[active, j : j + group], CHUNK, stoploss)
            if stoploss:
                val *= 2 * beta[active, None, None]
            total[active, j : j + group] += np.sum(c[:, None, :] * val, axis=-1)
        shape = s0[:, None] + np.arange(CHUNK)
        w = 2 * beta[active, None] * shape if stoploss else 1.0
        mass[active] += np.sum(c * w, axis=1)
        series.advance(CHUNK)
        used[active] = series.k
        e = error(series.k)
        rem[active] = np.maximum(full[active] - mass[active] * (1 - e), 0.0) + 4 * U * full[active]
        # the float sum of the weights carries ~ε per term, and each weight its rounding e:
        # below that the remainder is noise
        floor = (atol + ROUNDING * series.k + e) * full[active]
        done = rem[active] <= np.maximum(rtol * total[active].min(axis=1), floor)
        active = active[~done]
    err = rem + ROUNDING * used * full
    e = error(used)[:, None]
    return total * (1 - SLACK) * (1 - e), total * (1 + SLACK) * (1 + e), err


def chi2_mixture_tail(
    weights: ArrayLike,
    x: ArrayLike = 1.0,
    *,
    rtol: float = 1e-4,
    atol: float = 1e-13,
    kmax: int = 100_000,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Certified bounds on ``P(Σ_i λ_i Z_i² > x)``, Z_i independent standard normal.

    Parameters
    ----------
    weights : array_like, shape (P, r) or (r,)
        ``λ_i ≥ 0`` of each of ``P`` quadratic forms (eigenvalues of ``M Σ Mᵀ``).
    x : float or array_like, shape (P,)
        The threshold (1 for the normalised requirement).
    rtol, atol : float
        The series stops when its remainder is below ``rtol`` × the partial sum, or below
        ``atol`` (then the tail is certified to be below about ``atol``).
    kmax : int
        Most terms per form; a form that needs more gets a wider interval.

    Returns
    -------
    lower, upper : ndarray, shape (P,)
        ``lower ≤ P(Q > x) ≤ upper`` (the weights' rounding, :func:`weight_error`, is in the
        bounds; the Gamma factors are trusted to the library's accuracy, their recurrences'
        relative :data:`SLACK` added, with 8 ε per term more on the upper bound).

    Examples
    --------
    >>> from scipy.stats import chi2
    >>> lo, hi = chi2_mixture_tail([0.05, 0.05, 0.05])      # equal weights: 0.05 χ²₃
    >>> bool(lo[0] <= chi2.sf(20, 3) <= hi[0])
    True
    >>> lo, hi = chi2_mixture_tail([[0.04, 0.01], [0.03, 0.0]])
    >>> bool(np.all(hi - lo <= 1e-4 * lo))
    True
    """
    lam = np.atleast_2d(np.asarray(weights, dtype=float))
    P = len(lam)
    x = np.broadcast_to(np.asarray(x, dtype=float), (P,)).copy()
    lo, hi = np.zeros(P), np.ones(P)
    top = lam.max(axis=1, initial=0.0)
    pos = (top > 0) & (x > 0)
    hi[~pos & (x > 0)] = 0.0  # Q = 0 almost surely
    lo[x <= 0] = 1.0  # almost surely (Q ≥ 0 and P(Q = 0) < 1 for a non-zero form)
    # P(λmax χ²₁ > x) ≤ P(Q > x) ≤ P(λmax χ²_r > x): forms far below atol need no series
    r = lam.shape[1]
    crude_hi = np.where(pos, _chi2_sf(x / np.where(pos, top, 1.0), r), hi)
    far = pos & (crude_hi <= atol)
    hi[far] = crude_hi[far]
    lo[far] = _chi2_sf(x[far] / top[far], 1)
    pos &= ~far
    if not pos.any():
        return lo, hi
    idx = np.flatnonzero(pos)
    kept, m, beta, eps = _split(lam[idx])
    sub = lam[idx]
    xs = x[idx]
    r_small = ((sub > 0) & (sub < FLOOR * top[idx, None])).sum(axis=1)
    # u: the small eigenvalues exceed u with probability ≤ 1e-6 of a lower bound on the tail
    crude = _chi2_sf(xs / top[idx], 1)
    u = np.where(r_small > 0, eps * _chi2_isf(np.maximum(1e-6 * crude, 1e-300),
                                             np.maximum(r_small, 1)), 0.0)  # fmt: skip
    X = np.column_stack([xs, np.maximum(xs - u, 0.0)])
    low, high, err = _run(kept, m, beta, X, False, rtol, atol, kmax)
    small_tail = np.where(r_small > 0, _chi2_sf(u / np.where(eps > 0, eps, 1.0),
                                               np.maximum(r_small, 1)), 0.0)  # fmt: skip
    lo[idx] = np.clip(low[:, 0], 0.0, 1.0)
    hi[idx] = np.clip(high[:, 1] + err + small_tail, 0.0, 1.0)
    return lo, hi


def chi2_mixture_stoploss(
    weights: ArrayLike,
    t: ArrayLike,
    *,
    rtol: float = 1e-4,
    atol: float = 1e-16,
    kmax: int = 100_000,
) -> NDArray[np.float64]:
    """A certified upper bound on the stop-loss ``E (Q - t)₊`` of ``Q = Σ_i λ_i Z_i²``.

    Eigenvalues below ``FLOOR`` × λmax are bounded as for the tail: with ``Q_s ≤ ε χ²_s``,
    ``(a + b - t)₊ ≤ (a - (t - u))₊ + (b - u)₊`` for any ``u``, and ``u`` is taken where
    ``P(ε χ²_s > u) = 1e-12``.

    Parameters
    ----------
    weights : array_like, shape (P, r)
        ``λ_i ≥ 0``.
    t : array_like, shape (P, q)
        Thresholds per form.

    Examples
    --------
    >>> import numpy as np
    >>> from scipy.stats import chi2
    >>> sl = chi2_mixture_stoploss([[1.0]], [[2.0]])    # E (χ²₁ - 2)₊, by quadrature
    >>> from scipy.integrate import quad
    >>> ref = quad(lambda u: chi2.sf(u, 1), 2, np.inf)[0]
    >>> bool(ref <= sl[0, 0] <= ref * (1 + 1e-3))
    True
    """
    lam = np.atleast_2d(np.clip(np.asarray(weights, dtype=float), 0.0, None))
    T = np.atleast_2d(np.asarray(t, dtype=float))
    top = lam.max(axis=1, initial=0.0)
    out = np.zeros(T.shape)
    pos = top > 0
    if not pos.any():
        return out
    kept, m, beta, eps = _split(lam[pos])
    sub = lam[pos]
    r_small = ((sub > 0) & (sub < FLOOR * top[pos, None])).sum(axis=1)
    rs = np.maximum(r_small, 1)
    u = np.where(r_small > 0, eps * _chi2_isf(1e-12, rs), 0.0)
    _, high, err = _run(kept, m, beta, T[pos] - u[:, None], True, rtol, atol, kmax)
    # E (ε χ²_s - u)₊ = 2ε [a Q(a+1, y) - y Q(a, y)], a = s/2, y = u / 2ε
    a, y = rs / 2.0, u / (2.0 * np.where(eps > 0, eps, 1.0))
    small = np.where(r_small > 0, 2 * eps * (a * gammaincc(a + 1, y) - y * gammaincc(a, y)), 0.0)
    out[pos] = high + err[:, None] + np.maximum(small, 0.0)[:, None]
    return out
