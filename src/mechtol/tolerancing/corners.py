"""Worst corners of a tolerance box: the exact linear worst case without 2^l corners.

For a box ``|δx_j| ≤ Δ_j`` the largest ``‖J δx‖₂`` is reached at a corner
``δx = s ∘ Δ``, and ``max_s ‖J (s∘Δ)‖ = max_{‖w‖=1} Σ_j Δ_j |a_j·w|`` (``a_j`` the
columns of ``J``), reached at ``s = sign(Jᵀw)``.  So the only corners that can
be worst are the sign vectors of ``Jᵀw`` over the cells of the central
arrangement of hyperplanes ``{w : a_j·w = 0}`` in the column space of ``J``
(dimension ``r = rank J``): ``2l`` cells when ``r = 2``, ``l² - l + 2`` when
``r = 3`` (general position), and never more than ``2^l``.  The set does not
depend on ``Δ`` — it is computed once per pose.

Cells are enumerated through the rays of the arrangement: every cell's closure
contains a ray ``v`` (the intersection of ``r - 1`` hyperplanes); near ``v``
the signs of the hyperplanes not through ``v`` are those of ``a_j·v`` and the
hyperplanes through ``v`` form an arrangement one dimension lower, enumerated
recursively.  Zero columns take the sign ``+1`` (they do not matter) and
repeated or parallel columns are handled by the same recursion.
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import NDArray

__all__ = ["all_corners", "candidate_corners", "candidate_corners_batch", "worst_corner"]

_REL = 1e-10  # relative tolerance on |a_j·v| deciding that hyperplane j passes through v


def all_corners(l: int) -> NDArray[np.int8]:
    """Every sign vector of length ``l`` (``2^l`` rows); half of them when paired by ±."""
    return np.array(list(itertools.product((1, -1), repeat=l)), dtype=np.int8).reshape(-1, l)


_MERGE = 1e-9  # one tolerance for "parallel", "same ray" and "rank": directions closer merge


def _basis(J: NDArray) -> NDArray:
    """Unit columns of ``J`` in coordinates of its column space: ``(r, l)``, ``r = rank J``.

    The rank uses the same relative tolerance as the merging of parallel columns, so the
    arrangement never has fewer distinct normals than its dimension needs.
    """
    _, s, vt = np.linalg.svd(J, full_matrices=False)
    r = int(np.sum(s > s[0] * _MERGE)) if s.size and s[0] > 0 else 0
    return s[:r, None] * vt[:r]


def _unique_rows(S: NDArray[np.int8]) -> NDArray[np.int8]:
    """Distinct ±1 rows, sorted; packs each row into bytes first (``np.unique(axis=0)`` on
    small int8 rows was half of the corner enumeration's time)."""
    if len(S) <= 1:
        return S
    packed = np.packbits(S > 0, axis=1)
    keys = np.ascontiguousarray(packed).view(np.dtype((np.void, packed.shape[1]))).ravel()
    _, first = np.unique(keys, return_index=True)
    return S[np.sort(first)]


def _first_rows(X: NDArray) -> NDArray[np.int_]:
    """Indices of the first occurrence of each distinct row of a float array (rows compared
    bytewise: round before calling; ``+ 0.0`` makes -0.0 equal 0.0)."""
    X = np.ascontiguousarray(X + 0.0)
    keys = X.view(np.dtype((np.void, X.dtype.itemsize * X.shape[1]))).ravel()
    return np.sort(np.unique(keys, return_index=True)[1])


def _cells(A: NDArray) -> NDArray[np.int8]:
    """Sign vectors of ``Aᵀw`` over the cells of the arrangement (A: ``(r, m)``, full row rank)."""
    r = A.shape[0]
    norms = np.linalg.norm(A, axis=0)
    if r == 1:
        s = np.where(A[0] >= 0, 1, -1).astype(np.int8)
        return np.stack([s, -s])
    if r == 2:
        return _cells_2d(A)
    rays = _rays(A)
    if len(rays) == 0:  # numerically degenerate beyond the merge tolerance: enumerate all
        return _all_cells(A)
    d = rays @ A  # (rays, m)
    through = np.abs(d) <= _REL * norms * np.linalg.norm(rays, axis=1)[:, None]
    fixed = np.where(d > 0, 1, -1).astype(np.int8)
    out = []
    simple = through.sum(axis=1) == r - 1
    if simple.any():
        # general position at this ray: the r-1 hyperplanes through it take every sign pattern
        patterns = all_corners(r - 1)
        base = np.repeat(fixed[simple], len(patterns), axis=0)
        mask = np.repeat(through[simple], len(patterns), axis=0)
        fill = np.tile(patterns, (int(simple.sum()), 1)).ravel()
        base[mask] = fill
        out.append(base)
    for i in np.flatnonzero(~simple):
        z = np.flatnonzero(through[i])
        v = rays[i] / np.linalg.norm(rays[i])
        if z.size == 0:  # a ray of merged near-parallel normals only: no free signs
            sub_cells = np.ones((1, 0), np.int8)
        elif r == 3:  # the usual case: lines in the plane v⊥, which _cells_2d takes at any rank
            p1 = _cross3(v, np.eye(3)[int(np.argmin(np.abs(v)))])
            p1 /= np.sqrt(p1 @ p1)
            sub_cells = _cells_2d(np.stack([p1, _cross3(v, p1)]) @ A[:, z])
        else:
            P = np.linalg.svd(np.eye(r) - np.outer(v, v))[0][:, : r - 1]  # basis of v⊥
            sub = P.T @ A[:, z]
            sub = _basis(sub) if np.linalg.matrix_rank(sub) < r - 1 else sub
            sub_cells = _cells(sub) if sub.shape[0] else np.ones((1, z.size), np.int8)
        rows = np.repeat(fixed[i][None], len(sub_cells), axis=0)
        rows[:, z] = sub_cells
        out.append(rows)
    return _unique_rows(np.concatenate(out))


def _cross3(a: NDArray, b: NDArray) -> NDArray:
    """Cross product of two 3-vectors (np.cross costs 40 µs of axis handling per call)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def _cells_2d(A: NDArray) -> NDArray[np.int8]:
    """Cells of lines through the origin of a plane (A: ``(2, m)``): the sectors between
    consecutive lines, one direction inside each (the recursion's usual leaf, done directly).

    Lines closer than the merge tolerance count as one, as in :func:`_rays`.
    """
    ang = np.sort(np.mod(np.arctan2(A[1], A[0]) + np.pi / 2, np.pi))  # line directions in [0, π)
    keep = np.concatenate([[True], np.diff(ang) > _MERGE])
    if ang[-1] - ang[0] > np.pi - _MERGE and keep.sum() > 1:
        keep[-1] = False  # the last line is the first one again, across the wrap at π
    ang = ang[keep]
    nxt = np.concatenate([ang[1:], [ang[0] + np.pi]])
    mid = (ang + nxt) / 2  # one direction strictly inside each sector of the half plane
    u = np.stack([np.cos(mid), np.sin(mid)], axis=1)
    s = np.where(u @ A > 0, 1, -1).astype(np.int8)
    return np.concatenate([s, -s])


def _all_cells(A: NDArray) -> NDArray[np.int8]:
    """Every sign vector (for the rare arrangements the ray construction cannot resolve)."""
    if A.shape[1] > 20:
        raise ValueError(f"cannot enumerate 2^{A.shape[1]} corners of a degenerate arrangement")
    return all_corners(A.shape[1])


def _rays(A: NDArray) -> NDArray:
    """One direction (both signs) for every intersection of ``r - 1`` independent hyperplanes."""
    r, m = A.shape
    unit = A / np.linalg.norm(A, axis=0)
    # parallel hyperplanes give the same rays: keep one normal per direction
    key = np.round(unit * np.sign(unit[np.argmax(np.abs(unit), axis=0), np.arange(m)]), 9)
    N = unit[:, _first_rows(key.T)]
    if N.shape[1] < r - 1:
        return np.zeros((0, r))
    subsets = np.array(list(itertools.combinations(range(N.shape[1]), r - 1)))
    if r == 2:
        n = N[:, subsets[:, 0]].T
        v = np.stack([-n[:, 1], n[:, 0]], axis=1)
    elif r == 3:
        v = np.cross(N[:, subsets[:, 0]].T, N[:, subsets[:, 1]].T)
    else:
        v = np.array([np.linalg.svd(N[:, s].T)[2][-1] for s in subsets])
    nv = np.linalg.norm(v, axis=1)
    v = v[nv > 1e-12] / nv[nv > 1e-12, None]
    # three or more hyperplanes through one ray give it once per pair: keep it once
    lead = np.argmax(np.abs(v) > 1e-9, axis=1)
    v = v * np.sign(v[np.arange(len(v)), lead])[:, None]
    v = v[_first_rows(np.round(v, 9))]
    return np.concatenate([v, -v])


def _parallel_groups(J: NDArray) -> tuple[NDArray, tuple[NDArray, NDArray]]:
    """Representatives of parallel columns: a column ``c a_i`` has the sign ``sign(c) s_i``
    in every cell, so the arrangement is built on one column per direction."""
    unit = J / np.linalg.norm(J, axis=0)
    lead = np.argmax(np.abs(unit) > 1e-9, axis=0)
    sign = np.sign(unit[lead, np.arange(unit.shape[1])])
    key = np.round(unit * sign / _MERGE) * _MERGE
    key = key.T
    _, rep, inv = np.unique(key, axis=0, return_index=True, return_inverse=True)
    inv = inv.ravel()
    return rep, (inv, (sign * sign[rep[inv]]).astype(np.int8))


def candidate_corners(J: NDArray, *, half: bool = True) -> NDArray[np.int8]:
    """The corners that can be worst for ``‖J δx‖₂`` over any box, one pose.

    Parameters
    ----------
    J : ndarray, shape (n, l)
        Sensitivity Jacobian at one pose.
    half : bool
        Keep one of each ``±s`` pair (they give the same error).

    Returns
    -------
    ndarray of int8, shape (m, l)
        Sign vectors; ``m ≤ 2^l`` (``≤ 2^(l-1)`` with ``half``).
    """
    J = np.asarray(J, dtype=float)
    l = J.shape[1]
    norms = np.linalg.norm(J, axis=0)
    # the arrangement depends only on the column directions: normalise, so that a tiny column
    # (which may carry a huge tolerance) counts like any other; only exact zeros are dropped
    nz = norms > 0
    out = np.ones((1, l), dtype=np.int8)
    if nz.any():
        U = J[:, nz] / norms[nz]
        rep, factor = _parallel_groups(U)
        A = _basis(U[:, rep])
        cells = _cells(A) if A.shape[0] else np.ones((1, rep.size), np.int8)
        out = np.ones((cells.shape[0], l), dtype=np.int8)
        out[:, nz] = cells[:, factor[0]] * factor[1]
    if half:
        first = np.argmax(out != 0, axis=1)
        out = out * out[np.arange(len(out)), first][:, None]
        out = _unique_rows(out)
    return out


def worst_corner(J: NDArray, tolerances: NDArray, corners: NDArray | None = None) -> tuple:
    """Largest ``‖J (s∘Δ)‖`` over the candidate corners: ``(error, corner)``."""
    S = candidate_corners(J) if corners is None else corners
    e = np.linalg.norm((S * tolerances) @ J.T, axis=1)
    i = int(np.argmax(e))
    return float(e[i]), S[i]


# ----------------------------------------------------------------------- many poses at once
_GENERAL = 1e-6  # margins below which a pose is not "general position": the per-pose code


def candidate_corners_batch(J: NDArray) -> list[NDArray[np.int8]]:
    """:func:`candidate_corners` (one of each ± pair) of every pose of ``J`` ``(k, n, l)``.

    Poses of rank 2 or 3 (the smallest of those singular values above ``1e-6`` of the
    largest) are enumerated together, vectorised over poses.  In general position (no two
    columns within ``1e-6`` of parallel, no third hyperplane within ``1e-6`` of a ray): in the
    plane the cells lie between consecutive lines; in space every cell has a vertex ray
    ``a_i × a_j`` where the signs of the other columns are those of ``a_k · v`` and the two
    through it take all four patterns.  Structured poses (a robot's zero, repeated, parallel
    or coplanar columns) go through :func:`_structured`.  A pose with a margin between
    ``1e-10`` and ``1e-6`` (neither clearly degenerate nor clearly not), and every other rank,
    goes through :func:`candidate_corners`.  The sets are the same (as sets).
    """
    J = np.asarray(J, dtype=float)
    k, _, l = J.shape
    out: list[NDArray[np.int8] | None] = [None] * k
    if 3 <= l <= 64 and 0 < k:  # the packed keys of the unique rows hold 64 signs
        norms = np.linalg.norm(J, axis=1)  # (k, l)
        ok = np.all(norms > 0, axis=1)
        U = J / np.where(norms > 0, norms, 1.0)[:, None, :]
        s = np.linalg.svd(U, compute_uv=False)  # (k, min(n, l))
        rank = np.sum(s > s[:, :1] * _MERGE, axis=1)
        for r, fn in ((2, _general_2d), (3, _general_3d)):
            if r > s.shape[1]:
                continue
            idx = np.flatnonzero((rank == r) & (s[:, r - 1] > _GENERAL * s[:, 0]))
            _fill(out, idx[ok[idx]], lambda part, fn=fn: fn(U[part]), 2 * l**3)
            rest = np.array([q for q in idx if out[q] is None], dtype=int)
            _fill(out, rest, lambda part, r=r: _structured(U[part], r), l**3, sample=False)
    return [candidate_corners(J[q]) if S is None else S for q, S in enumerate(out)]


def _fill(out: list, idx: NDArray, fn, cost: int, sample: bool = True) -> None:
    """``out[q] = fn(chunk)[...]`` over chunks of ``idx`` of bounded memory (``cost`` bytes a
    pose).  With ``sample``, a first 16 poses that all fail stop the rest (structured
    robots are never in general position: the general path would be wasted there)."""
    start = 0
    if sample:
        head = idx[:16]
        for q, S in zip(head, fn(head)):
            out[q] = S
        if idx.size > 64 and all(out[q] is None for q in head):
            return
        start = head.size
    step = max(1, 4_000_000 // cost)
    for c in range(start, idx.size, step):
        part = idx[c : c + step]
        for q, S in zip(part, fn(part)):
            out[q] = S


def _basis_batch(U: NDArray, r: int) -> NDArray:
    """Coordinates ``(k, r, l)`` of unit columns in an orthonormal basis of their span."""
    u, _, _ = np.linalg.svd(U, full_matrices=False)
    return np.einsum("kni,knl->kil", u[:, :, :r], U)


def _canonical_unique(S: NDArray[np.int8]) -> list[NDArray[np.int8]]:
    """Per pose, the distinct rows of ``S`` ``(k, R, l)`` up to sign (first entry +1), in
    order of first appearance; rows are compared as packed bit keys (no large temporaries)."""
    k, R, _ = S.shape
    pos = S > 0
    flip = ~pos[:, :, 0]  # rows whose first entry is -1 are negated
    packed = np.packbits(pos ^ flip[:, :, None], axis=2)  # (k, R, ceil(l/8))
    keys = np.zeros((k, R), dtype=np.uint64)
    for b in range(packed.shape[2]):
        keys = (keys << np.uint64(8)) | packed[:, :, b].astype(np.uint64)
    order = np.argsort(keys, axis=1, kind="stable")
    ks = np.take_along_axis(keys, order, axis=1)
    first = np.ones((k, R), dtype=bool)
    first[:, 1:] = ks[:, 1:] != ks[:, :-1]
    sign = np.where(flip, np.int8(-1), np.int8(1))
    out = []
    for q in range(k):
        rows = np.sort(order[q, first[q]])
        out.append(S[q, rows] * sign[q, rows, None])
    return out


def _general_2d(U: NDArray) -> list[NDArray[np.int8] | None]:
    """Lines through the origin of a plane: one direction strictly inside each sector."""
    A = _basis_batch(U, 2)  # (k, 2, l)
    ang = np.sort(np.mod(np.arctan2(A[:, 1], A[:, 0]) + np.pi / 2, np.pi), axis=1)
    gaps = np.diff(np.concatenate([ang, ang[:, :1] + np.pi], axis=1), axis=1)
    nxt = np.concatenate([ang[:, 1:], ang[:, :1] + np.pi], axis=1)
    mid = (ang + nxt) / 2
    u = np.stack([np.cos(mid), np.sin(mid)], axis=2)  # (k, l, 2)
    S = np.where(np.einsum("kmi,kil->kml", u, A) > 0, np.int8(1), np.int8(-1))
    res = _canonical_unique(S)
    bad = np.min(gaps, axis=1) <= _GENERAL
    return [None if b else s for b, s in zip(bad, res)]


def _general_3d(U: NDArray) -> list[NDArray[np.int8] | None]:
    """Planes through the origin of 3-space: the cells around every vertex ray."""
    A = _basis_batch(U, 3)  # (k, 3, l)
    k, _, l = A.shape
    i, j = np.triu_indices(l, 1)
    P = len(i)
    v = np.cross(A[:, :, i], A[:, :, j], axis=1)  # (k, 3, P)
    nv = np.linalg.norm(v, axis=1)  # (k, P): sin of the angle between columns i and j
    v = v / np.where(nv > 0, nv, 1.0)[:, None, :]
    d = np.einsum("kip,kil->kpl", v, A)  # (k, P, l)
    through = np.zeros((P, l), dtype=bool)
    through[np.arange(P), i] = True
    through[np.arange(P), j] = True
    margin = np.where(through[None], np.inf, np.abs(d)).min(axis=(1, 2))
    good = (nv.min(axis=1) > _GENERAL) & (margin > _GENERAL)
    out: list[NDArray[np.int8] | None] = [None] * k
    g = np.flatnonzero(good)
    if g.size:  # rows only for the poses in general position (structured robots are not)
        S = np.empty((g.size, 4, P, l), dtype=np.int8)
        S[:] = np.where(d[g] > 0, np.int8(1), np.int8(-1))[:, None]
        for n, (si, sj) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
            S[:, n, np.arange(P), i] = si
            S[:, n, np.arange(P), j] = sj
        for q, rows in zip(g, _canonical_unique(S.reshape(g.size, 4 * P, l))):
            out[q] = rows
    return out


# ----------------------------------------------- structured arrangements, many poses at once
def _structured(U: NDArray, r: int) -> list[NDArray[np.int8] | None]:
    """Cells of rank-``r`` (2 or 3) arrangements with zero, parallel and coplanar columns,
    vectorised over poses (unit columns ``U`` ``(k, n, l)``, exact zeros allowed).

    One column per direction carries the signs of its parallel copies; in the plane the
    cells lie between consecutive distinct lines; in space every cell has a vertex ray
    ``a_i × a_j``, near which the hyperplanes not through it keep the signs of ``a_k · v``
    and those through it (a set ``Z``, ordered by angle in ``v⊥``) take the ``2|Z|`` patterns
    of their sectors.  Each ray is taken once, from its two smallest columns.  A pose where a
    distance or margin lies between ``1e-10`` and ``1e-6`` gives None (the per-pose code).
    """
    A = _basis_batch(U, r)  # (k, r, l)
    k, _, l = A.shape
    rep, factor, live, bad = _directions(A, np.linalg.norm(U, axis=1) > 0)
    isrep = live & (rep == np.arange(l))
    if r == 2:  # the plane itself: every direction is a line of the one leaf
        e = np.eye(2)
        leaf = (A, np.arange(k), np.tile(e[0], (k, 1)), np.tile(e[1], (k, 1)), isrep)
        rows, pose, narrow = _sectors(*leaf, np.ones((k, l), np.int8))
    else:  # columns that copy another at every pose (a robot's structure) leave the pairs
        used = np.flatnonzero(isrep.any(axis=0))
        sub, pose, narrow = _rays_3d(A[:, :, used], isrep[:, used], bad)
        rows = np.ones((len(sub), l), np.int8)
        rows[:, used] = sub
    bad[narrow] = True
    # +1 on exact zero columns, as candidate_corners does, before it takes one of each ± pair:
    # so a zero column gets both signs where the other cell of the pair (near -v) is kept
    dead = ~live[pose].all(axis=1)
    rows, pose = np.concatenate([rows, -rows[dead]]), np.concatenate([pose, pose[dead]])
    # rows compared as bit keys of the columns that count (one per direction, and the zero
    # ones), negated where the first column is -1: the copies are filled in once rows are few
    flip = live[pose, 0] & (rows[:, 0] < 0)
    counted, zeros = _keys(isrep | ~live), _keys(~live)
    keys = (_keys(rows > 0) | zeros[pose]) & counted[pose]
    keys = np.where(flip, keys ^ counted[pose], keys)
    pose, keep = _unique_pairs(pose, keys, 8 * -(-l // 8))
    kept = rows[keep]
    kept[~live[pose]] = 1
    kept *= np.where(flip[keep], np.int8(-1), np.int8(1))[:, None]
    full = np.take_along_axis(kept, rep[pose], axis=1) * factor[pose]
    return _split(full, pose, k, bad)


def _directions(A: NDArray, live: NDArray) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Per pose, the first column of each direction (``rep``), the sign of each column
    relative to it (``factor``), the nonzero columns and the poses with an unclear pair."""
    l = A.shape[2]
    sg = np.where(np.einsum("kri,krj->kij", A, A) >= 0, 1.0, -1.0)
    dist = np.linalg.norm(A[:, :, :, None] - sg[:, None] * A[:, :, None, :], axis=1)
    both = live[:, :, None] & live[:, None, :]
    same = both & (dist <= _REL)
    bad = np.any(both & (dist > _REL) & (dist <= _GENERAL), axis=(1, 2))
    rep = np.where(live, np.argmax(same, axis=1), np.arange(l))
    factor = np.take_along_axis(sg, rep[:, None, :], axis=1)[:, 0].astype(np.int8)
    return rep, factor, live, bad


def _rays_3d(A: NDArray, isrep: NDArray, bad: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """The cells around every vertex ray of rank-3 arrangements (one column per direction)."""
    l = A.shape[2]
    i, j = np.triu_indices(l, 1)
    pair = isrep[:, i] & isrep[:, j] & ~bad[:, None]  # (k, P)
    v = np.cross(A[:, :, i], A[:, :, j], axis=1)  # (k, 3, P)
    nv = np.linalg.norm(v, axis=1)
    v = v / np.where(nv > 0, nv, 1.0)[:, None, :]
    d = np.einsum("kip,kil->kpl", v, A)  # (k, P, l)
    cols, ad = np.arange(l), np.abs(d)
    through = isrep[:, None, :] & (ad <= _REL)
    through |= (cols == i[:, None]) | (cols == j[:, None])
    unclear = isrep[:, None, :] & ~through & (ad <= _GENERAL)
    bad = bad | np.any(pair & (np.any(unclear, axis=2) | (nv <= _GENERAL)), axis=1)
    # a ray is taken from its two smallest columns: no other column through it below j
    first = np.sum(through & (cols < j[:, None]), axis=2) == 1
    qs, ps = np.nonzero(pair & first & ~bad[:, None])
    fixed = np.where(d[qs, ps] > 0, np.int8(1), np.int8(-1))
    Z = through[qs, ps]
    simple = Z.sum(axis=1) == 2  # the usual ray: its two hyperplanes take all four patterns
    rows = np.repeat(fixed[simple][:, None], 4, axis=1)  # (rays, 4, l)
    n = np.arange(len(rows))
    rows[n, :, i[ps[simple]]] = [1, 1, -1, -1]
    rows[n, :, j[ps[simple]]] = [1, -1, 1, -1]
    at = np.repeat(qs[simple], 4)
    qs, ps, fixed, Z = qs[~simple], ps[~simple], fixed[~simple], Z[~simple]
    p1 = A[qs, :, i[ps]]  # in v⊥: v = a_i × a_j
    p2 = np.cross(v[qs, :, ps], p1)
    more, pose, narrow = _sectors(A[qs], qs, p1, p2, Z, fixed)
    pose = np.concatenate([at, pose])
    return np.concatenate([rows.reshape(-1, l), more]), pose, narrow


def _sectors(
    A: NDArray, qs: NDArray, p1: NDArray, p2: NDArray, Z: NDArray, fixed: NDArray
) -> tuple[NDArray, NDArray, NDArray]:
    """For each of ``n`` leaves (columns ``A`` ``(n, r, l)`` of pose ``qs``, plane basis
    ``p1, p2`` ``(n, r)``, lines ``Z`` ``(n, l)``): the rows ``fixed`` with ``Z`` replaced by the
    signs of every sector of the lines ``Z`` in that plane, both signs.  Returns the rows
    ``(R, l)``, their poses, and the poses of leaves with a sector narrower than ``1e-6``."""
    nz = Z.sum(axis=1)
    if nz.size == 0:
        return np.zeros((0, A.shape[2]), np.int8), qs[:0], qs[:0]
    x = np.einsum("ni,nil->nl", p1, A)
    y = np.einsum("ni,nil->nl", p2, A)
    ang = np.where(Z, np.mod(np.arctan2(y, x) + np.pi / 2, np.pi), np.inf)
    zmax = int(nz.max())
    angs = np.sort(ang, axis=1)[:, :zmax]
    s = np.arange(zmax)
    valid = s < nz[:, None]
    nxt = np.where(s + 1 < nz[:, None], angs[:, np.minimum(s + 1, zmax - 1)], angs[:, :1] + np.pi)
    narrow = np.any(valid & (nxt - angs <= _GENERAL), axis=1)
    mid = np.where(valid, (angs + nxt) / 2, 0.0)
    w = np.cos(mid)[..., None] * p1[:, None] + np.sin(mid)[..., None] * p2[:, None]
    pat = np.where(np.einsum("nsi,nil->nsl", w, A) > 0, np.int8(1), np.int8(-1))
    plus = np.where(Z[:, None], pat, fixed[:, None])[valid]  # (R, l)
    minus = np.where(Z[:, None], -pat, fixed[:, None])[valid]
    pose = np.repeat(qs, nz)
    return np.concatenate([plus, minus]), np.concatenate([pose, pose]), qs[narrow]


def _keys(B: NDArray[np.bool_]) -> NDArray[np.uint64]:
    """Each row of booleans ``(m, l)``, ``l ≤ 64``, packed into one integer."""
    packed = np.packbits(B, axis=1)
    keys = np.zeros(len(B), dtype=np.uint64)
    for b in range(packed.shape[1]):
        keys = (keys << np.uint64(8)) | packed[:, b].astype(np.uint64)
    return keys


def _unique_pairs(pose: NDArray, keys: NDArray[np.uint64], bits: int) -> tuple[NDArray, NDArray]:
    """The distinct ``(pose, key)`` pairs (keys of ``bits`` bits), sorted by pose: their poses
    and first indices."""
    if len(pose) and int(pose.max()).bit_length() + bits <= 64:  # one sort of one key
        ks = (pose.astype(np.uint64) << np.uint64(bits)) | keys
        order = np.argsort(ks, kind="stable")
        ks = ks[order]
        first = np.ones(len(order), dtype=bool)
        first[1:] = ks[1:] != ks[:-1]
        return pose[order[first]], order[first]
    order = np.lexsort((keys, pose))
    ks, ps = keys[order], pose[order]
    first = np.ones(len(order), dtype=bool)
    first[1:] = (ks[1:] != ks[:-1]) | (ps[1:] != ps[:-1])
    return ps[first], order[first]


def _split(S: NDArray[np.int8], pose: NDArray, k: int, bad: NDArray) -> list:
    """Rows grouped by pose (sorted) as one array a pose; None for the ``bad`` poses."""
    counts = np.bincount(pose, minlength=k)
    groups = np.split(S, np.cumsum(counts)[:-1])
    return [None if bad[q] or counts[q] == 0 else groups[q] for q in range(k)]
