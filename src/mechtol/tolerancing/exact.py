"""The exact method: the globally optimal box for the linearised model at every pose.

For the linearised model the box ``|δx_i| ≤ Δ_i`` has no reject iff
``max_s ‖J_k (s∘Δ)‖ ≤ C`` at every pose ``k``, the maximum being over the candidate corners
of :mod:`mechtol.tolerancing.corners`.  Maximising ``Σ w_i log Δ_i`` (or minimising a cost)
under these second-order-cone constraints is convex: it is solved globally (Clarabel
directly for the volume, :mod:`.cones`; cvxpy + Clarabel for a cost) by constraint
generation driven by the exact worst-corner oracle, and certified by a Lagrangian dual
bound.  Only this module, :mod:`.cones` and :mod:`.paper` talk to the solvers.
"""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from .._validation import frozen
from ..errors import SolverError
from .box import (
    FEAS,
    InfeasibleToleranceError,
    Influence,
    Setup,
    ToleranceBox,
    budget_shares,
    finish,
    objective_text,
)
from .cones import max_geo_mean
from .cost import CostModel
from .options import Status

__all__ = ["exact_box", "solve"]


def worst_of(problem, z: NDArray, rows: NDArray, C: float) -> tuple[NDArray, NDArray]:
    """Exact worst normalised error and corner of the given rows (``M = virtual · C``)."""
    return problem.worst_rows(z * C, rows)


def candidates(problem, z: NDArray, C: float, above: float) -> NDArray:
    """The rows whose worst error may exceed ``above``: the others' upper bound does not."""
    return problem.rows_reaching(z * C, above)


def top_row(problem, z: NDArray, C: float, first) -> tuple[float, int, NDArray]:
    """The largest worst error over every row, its row and corner: the rows in ``first``
    (likely binding) are evaluated, then only those whose upper bound exceeds their best."""
    rows, err, S = problem.leading_rows(z * C, 0.0, list(first))
    i = int(np.argmax(err))
    return float(err[i]), int(rows[i]), S[i]


def _inert_at_maximum(st: Setup) -> Setup:
    """A variable with no effect at any row (to rounding: a parameter calibration absorbs)
    and a finite maximum takes it in every optimum; fixing it there keeps it out of the
    interior-point method, whose progress it stalls (seen with 3 mm maxima)."""
    col = np.linalg.norm(st.M, axis=1).max(axis=0)
    grouped = {j for g in st.groups for j in g}
    inert = [j for j in np.flatnonzero(col <= 1e-12 * col.max()) if np.isfinite(st.hi[j])
             and j not in grouped and j not in st.fixed]  # fmt: skip
    if not inert:
        return st
    return replace(st, fixed={**st.fixed, **{int(j): float(st.hi[j]) for j in inert}})


def exact_box(st: Setup, cost: CostModel | None, max_rounds: int, t0: float) -> ToleranceBox:
    st = _inert_at_maximum(st)
    C = st.acc.scale
    M = st.M * C  # requirement ‖M_k z‖ ≤ 1 with Δ = C z
    k = len(M)
    lo, hi = st.lo / C, st.hi / C
    _check_minimum(st, lo)
    c = _column_scale(M, hi)
    if st.acc.per_axis:
        return _per_axis_box(st, cost, M, c, lo, hi, t0)
    # the volume goes to Clarabel directly; a cost through cvxpy (its atoms model the cost)
    program = _cvxpy_program(st, cost, c, lo, hi) if cost is not None else None
    ref = _cost_ref(st, cost)
    active = _initial_active(st.problem, M, c, C)
    rounds = 0
    while True:
        rounds += 1
        pairs = [(q, s) for q in sorted(active) for s in active[q].values()]
        stack = np.stack([M[q] * s for q, s in pairs])  # (m, n, l) = J diag(s)
        y, lam, value = _solve_cones(st, program, stack / c, c, lo, hi, len(active) < k)
        if y is None:
            # the poses chosen so far leave a direction unbounded: start from all of them
            for q, s in _initial_active(st.problem, M, c, C, every=True).items():
                active.setdefault(q, {}).update(s)
            continue
        zv = y / c
        added = _add_violated(st.problem, active, zv, C)
        if added == 0 or rounds >= max_rounds:
            break
    zv = _onto_bounds(st, zv, lo, hi)
    worst, q, corner = top_row(st.problem, zv, C, active)
    if worst > 1.0:
        # the solver meets the cones to ~1e-8; shrink uniformly (errors are homogeneous of
        # degree 1 in Δ) so that the exact oracle certifies the box, never above C
        zv = zv / (worst * (1 + 1e-12))
    # duals are in units of the solved objective; express them in objective units
    # (log-volume: d(Σ w ln z) = Σw · dG / G for the geometric mean G)
    unit = ref if cost is not None else float(st.weights.sum()) / value
    lam = np.clip(lam, 0, None) * unit
    box = _certified(st, cost, zv, (lam, stack, pairs), (rounds, len(pairs)), t0, ref, (q, corner))
    if added:
        return replace(box, status="not converged")
    return box


def _add_violated(problem, active: dict, z: NDArray, C: float) -> int:
    """Add, at every row that may be violated (its upper bound above ``1 + FEAS``), its most
    violated corner not yet in the program; the number added."""
    rows = candidates(problem, z, C, 1 + FEAS)
    err, S = worst_of(problem, z, rows, C)
    added = 0
    for q, e, s in zip(rows[err > 1 + FEAS], err[err > 1 + FEAS], S[err > 1 + FEAS]):
        q, key = int(q), s.tobytes()
        if key in active.get(q, {}):
            # the worst is in the program and still violated (an inaccurate solve): the
            # most violated of the others, from the row's own candidates
            T = problem.row_corners(q)
            e = np.linalg.norm(T @ (problem.virtual[q] * (C * z)).T, axis=1)
            e[[i for i, t in enumerate(T) if t.tobytes() in active[q]]] = -np.inf
            i = int(np.argmax(e))
            if e[i] <= 1 + FEAS:
                continue
            s, key = T[i], T[i].tobytes()
        active.setdefault(q, {})[key] = s
        added += 1
    return added


def _column_scale(M: NDArray, hi: NDArray) -> NDArray:
    """The solver works on y = c ∘ z with c_j the largest effect of variable j: columns whose
    effects differ by orders of magnitude would otherwise stall the interior-point method."""
    l = M.shape[2]
    c = np.linalg.norm(M, axis=1).max(axis=0)
    # a negligible column (1e-16 of the largest, say) would scale its variable below the
    # solver's resolution, and its bounds with it: floor the scale
    c = np.maximum(c, 1e-8 * c.max()) if c.max() > 0 else np.ones(l)
    # a maximum far below the variable's natural size (C / its effect) would leave y tiny
    # beside the others and stall the solver (boxes 3x below the optimum): scale such a
    # variable by its maximum instead, so that 0 < y ≤ 1
    small = np.isfinite(hi) & (hi * c < 1.0)
    return np.where(small, 1.0 / np.where(small, hi, 1.0), c)


def _equalities(st: Setup, c: NDArray) -> tuple[NDArray, NDArray]:
    """Groups (c_j y_g0 = c_g0 y_j) and fixed values (y_i = c_i v / C) as ``E y = f``."""
    l = len(c)
    rows, rhs = [], []
    for g in st.groups:
        for j in g[1:]:
            e = np.zeros(l)
            e[g[0]], e[j] = c[j], -c[g[0]]
            rows.append(e)
            rhs.append(0.0)
    for i, v in st.fixed.items():
        e = np.zeros(l)
        e[i] = 1.0
        rows.append(e)
        rhs.append(v / st.acc.scale * c[i])
    return np.array(rows).reshape(-1, l), np.array(rhs)


def _cost_ref(st: Setup, cost: CostModel | None) -> float:
    """The cost of the box Δ = C: the cost objective is divided by it (sane magnitudes)."""
    if cost is None:
        return 1.0
    return cost.cost(np.full(len(st.lo), st.acc.scale)) or 1.0


def _solve_cones(st, program, R, c, lo, hi, unbounded_ok):
    """The program with the cones ``‖R_m y‖ ≤ 1``: ``(y, multipliers, objective)``, or
    ``y = None`` when the cones so far leave it unbounded."""
    if program is None:
        E, f = _equalities(st, c)
        sol = max_geo_mean(R, st.weights, np.maximum(lo, 1e-12) * c, hi * c, E, f)
        if sol.status == "unbounded" and unbounded_ok:
            return None, None, np.inf
        if sol.status not in ("optimal", "inaccurate"):
            raise SolverError("the convex solver (Clarabel) on the synthesis problem",
                              sol.detail, _ADVICE)  # fmt: skip
        return sol.y, sol.duals, sol.value
    cp, y, obj, base = program
    l = len(c)
    soc = cp.SOC(np.ones(len(R)), cp.reshape(R.reshape(-1, l) @ y, (len(R), R.shape[1]),
                                             order="C"), axis=1)  # fmt: skip
    prob = cp.Problem(obj, [*base, soc])
    solve(prob, unbounded_ok=unbounded_ok)
    if y.value is None:
        return None, None, np.inf
    return np.asarray(y.value), np.asarray(soc.dual_variables[0].value).ravel(), prob.value


def _cvxpy_program(st: Setup, cost: CostModel | None, c, lo, hi):
    """The variable, objective and bounds in cvxpy (cost objectives): ``(cp, y, obj, base)``."""
    import cvxpy as cp

    l, C = len(c), st.acc.scale
    y = cp.Variable(l, pos=True)
    z = cp.multiply(1.0 / c, y)
    base = [y >= np.maximum(lo, 1e-12) * c]
    finite_hi = np.isfinite(hi)
    if finite_hi.any():
        base.append(y[finite_hi] <= (hi * c)[finite_hi])
    E, f = _equalities(st, c)
    if len(E):
        base.append(E @ y == f)
    if cost is None:
        # cvxpy rounds the weights to fractions of max_denom: 2^20 keeps them to ~1e-6
        obj = cp.Maximize(cp.geo_mean(y, p=list(st.weights), max_denom=2**20)
                          if np.any(st.weights != 1) else cp.geo_mean(y))  # fmt: skip
    else:
        obj = cp.Minimize(_cost_expr(cp, cost, z, C, l) / _cost_ref(st, cost))
    return cp, y, obj, base


def _per_axis_box(st, cost, M, c, lo, hi, t0) -> ToleranceBox:
    """Per-axis accuracy: the worst case is linear, one LP row per pose and output."""
    k, n, l = M.shape
    C = st.acc.scale
    cp, y, obj, base = _cvxpy_program(st, cost, c, lo, hi)
    A = np.abs(M).reshape(k * n, l)
    lin = (A / c) @ y <= 1
    prob = cp.Problem(obj, [*base, lin])
    solve(prob)
    zv = _onto_bounds(st, np.asarray(y.value) / c, lo, hi)
    zv = zv / max(1.0, float((A @ zv).max()) * (1 + 1e-12))
    ref = _cost_ref(st, cost)
    unit = ref if cost is not None else float(st.weights.sum()) / float(prob.value)
    lam = np.clip(np.asarray(lin.dual_value).ravel(), 0, None) * unit
    errs, corners = st.problem.worst_corners(zv * C)  # per axis: sign(M_i) of the worst row
    q = int(np.argmax(errs))
    return _certified(st, cost, zv, (lam, A, None), (1, k * n), t0, ref, (q, corners[q]))


def _onto_bounds(st: Setup, zv: NDArray, lo: NDArray, hi: NDArray) -> NDArray:
    """The solver's point clipped into its bounds (it meets them only to its tolerance);
    fixed values exactly.  Lowering a tolerance never raises the worst error."""
    out = np.clip(zv, lo, hi)
    for i, v in st.fixed.items():
        out[i] = v / st.acc.scale
    return out


def _initial_active(problem, M: NDArray, c: NDArray, C: float, every: bool = False) -> dict:
    """The first constraints: the worst corner, at a reference box, of the poses that matter.

    The reference box gives each variable an error share 1/l at its strongest pose.  The
    program starts from the most loaded poses (by exact worst error; only the poses whose
    upper bound can reach them are evaluated) and the strongest pose of every variable
    (so that no variable is left unbounded); constraint generation adds the rest where
    violated.  With ``every``, all poses: the program with one cone per pose (small
    problems).  Returns ``{row: {corner bytes: corner}}``.
    """
    k, _, l = M.shape
    z = 1.0 / (l * c)
    # multipliers on at most l cones certify the optimum (Carathéodory on the KKT conditions):
    # a few more than l rows usually hold them, and each cone costs the solver (4 l + 50 rows
    # made 2R at 100 poses twice as slow as brute force)
    start = 2 * l + 10
    if every or k <= start:
        chosen = np.arange(k)
    else:
        strongest = np.argmax(np.linalg.norm(M, axis=1), axis=0)  # (l,) pose per variable
        chosen = np.union1d(_most_loaded(problem, z, C, start), strongest)
    _, S = worst_of(problem, z, chosen, C)
    return {int(q): {s.tobytes(): s} for q, s in zip(chosen, S)}


def _most_loaded(problem, z: NDArray, C: float, n: int) -> NDArray:
    """The ``n`` rows of largest exact worst error at ``z``, evaluating only the rows whose
    upper bound reaches the ``n``-th largest error among the ``4 n`` of largest bound."""
    if problem.all_corners_shared:  # all rows at once
        return np.argsort(-worst_of(problem, z, None, C)[0], kind="stable")[:n]
    likely = np.argsort(-problem.upper_bounds(z * C))[: 4 * n]
    worst, _ = worst_of(problem, z, likely, C)
    more = np.setdiff1d(candidates(problem, z, C, np.sort(worst)[-n]), likely)
    rows = np.concatenate([likely, more])
    worst = np.concatenate([worst, worst_of(problem, z, more, C)[0]])
    return rows[np.argsort(-worst, kind="stable")[:n]]


def _certified(st, cost, zv, dual, counts, t0, ref, top=None):
    """The box with its certificate: a Lagrangian dual bound and the influences.  ``dual`` is
    the multipliers with their constraint rows and (for norm rows) their (pose, corner)
    pairs, ``counts`` the rounds and constraints it took."""
    lam, rows, pairs = dual
    rounds, ncons = counts
    C = st.acc.scale
    M = st.M * C
    d = zv * C
    value = _obj_value(st, cost, d)
    if pairs is None:  # per-axis: linear rows a ≥ 0 with ‖·‖ = a·z
        grad = lam @ rows
        poses = lam.reshape(len(M), -1).sum(axis=1)
    else:
        v = np.einsum("mnl,l->mn", rows, zv)
        v /= np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-300)
        grad = np.einsum("m,mn,mnl->l", lam, v, rows)  # Σ λ_m M̃_mᵀ v_m
        poses = np.zeros(len(st.problem.jacobians))
        np.add.at(poses, st.problem.owner[[q for q, _ in pairs]], lam)  # rows → their pose
    bound = _dual_bound(st, cost, grad, float(lam.sum()), ref)
    gap = (bound - value) if cost is None else (value - bound)
    gap = max(gap, 0.0) / max(1.0, abs(value))
    # the certificate decides: a feasible box (checked by the exact oracle) whose value is
    # within 1e-6 of a Lagrangian bound is optimal, whatever the solver's own flag says
    status: Status = "optimal" if gap <= 1e-6 else "optimal (inaccurate)"
    influence = _influence(st, M, zv, poses, grad, top)
    return finish(
        "exact",
        st,
        d,
        objective_text(st, cost),
        value,
        status,
        t0,
        duality_gap=gap,
        iterations=rounds,
        constraints=ncons,
        influence=influence,
    )


def _blocks(st: Setup) -> list[tuple[list[int], float, float, float | None]]:
    """Variables tied together (groups, fixed values): (indices, low, high, fixed z or None)."""
    C = st.acc.scale
    parent = list(range(len(st.lo)))

    def root(i: int) -> int:
        while parent[i] != i:
            i = parent[i]
        return i

    for g in st.groups:
        for j in g[1:]:
            parent[root(j)] = root(g[0])
    members: dict[int, list[int]] = {}
    for i in range(len(parent)):
        members.setdefault(root(i), []).append(i)
    out = []
    for idx in members.values():
        fix = [st.fixed[i] / C for i in idx if i in st.fixed]
        out.append(
            (
                idx,
                float(np.max(st.lo[idx])) / C,
                float(np.min(st.hi[idx])) / C,
                fix[0] if fix else None,
            )
        )
    return out


def _dual_bound(
    st: Setup, cost: CostModel | None, grad: NDArray, lam_sum: float, ref: float
) -> float:
    """Lagrangian bound from the multipliers: ≥ the optimum (volume) or ≤ it (cost).

    With ``u_m = -λ_m v_m`` (``v_m`` the unit error direction) every cone term is bounded
    by ``λ_m - λ_m v_mᵀ M̃_m z``, so ``D = Σλ + sup_z [f(z) - gᵀz]`` over the bounds,
    groups and fixed values, which separates into one-dimensional problems.
    """
    C = st.acc.scale
    total = lam_sum if cost is None else -lam_sum
    for idx, low, high, fix in _blocks(st):
        G = float(grad[idx].sum())
        low = max(low, 1e-12)
        if cost is None:
            W = float(st.weights[idx].sum())
            t = fix if fix is not None else (np.clip(W / G, low, high) if G > 0 else high)
            if not np.isfinite(t):
                return np.inf
            total += W * np.log(C * t) - G * t  # in SI units, as the objective value
        else:

            def f(logt: float, idx=idx, G=G) -> float:
                t = np.exp(logt)
                block = cost.terms(np.full(len(st.lo), C * t))[idx]  # the block at Δ = C t
                return float(np.sum(block)) + G * t  # multipliers are in cost units already

            if fix is not None:
                total += f(np.log(fix))
                continue
            from scipy.optimize import minimize_scalar  # a cost objective only

            hi_t = high if np.isfinite(high) else 1e8
            res = minimize_scalar(
                f, bounds=(np.log(low), np.log(hi_t)), method="bounded", options={"xatol": 1e-12}
            )
            total += min(float(res.fun), f(np.log(low)), f(np.log(hi_t)))
    return total


def _cost_expr(cp, cost: CostModel, z, C: float, l: int):
    """The cost as a cvxpy expression of the scaled variable ``z = Δ / C`` (coefficients
    rescaled rather than ``C z`` inside the cones: the solver stays well conditioned)."""

    def power(d, p):  # cvxpy's power takes one scalar exponent
        return cp.hstack([cp.power(d[i], p[i]) for i in range(l)])

    return cp.sum(cost.rescaled(C).terms(z, (cp.multiply, cp.inv_pos, cp.exp, power)))


def _obj_value(st: Setup, cost: CostModel | None, d: NDArray) -> float:
    return cost.cost(d) if cost is not None else float(st.weights @ np.log(d))


_ADVICE = (
    "try fewer poses or tolerances, a maximum on the tolerances whose effect is negligible, "
    "tolerance bounds in the same order of magnitude, or method='sufficient'"
)


def solve(prob, *, unbounded_ok: bool = False) -> None:
    """Clarabel with tight tolerances, then its defaults if that fails (large problems).

    Raises SolverError unless the solve ends optimal (or unbounded, when the caller can
    add constraints: a subset of the poses may leave a direction free)."""
    import cvxpy as cp

    inaccurate = None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for opts in ({"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10}, {}):
            try:
                prob.solve(solver="CLARABEL", **opts)
            except cp.error.SolverError:
                continue
            if prob.status == "optimal":
                return
            if prob.status == "optimal_inaccurate" and inaccurate is None:
                # tight tolerances can stall on degenerate programs (equal columns, rank 1)
                # where the defaults converge: try them before settling
                inaccurate = opts
        if prob.status == "optimal_inaccurate":
            return
        if inaccurate is not None:
            prob.solve(solver="CLARABEL", **inaccurate)
            return
    if unbounded_ok and prob.status in ("unbounded", "unbounded_inaccurate"):
        return
    raise SolverError("the convex solver (Clarabel) on the synthesis problem",
                      str(prob.status), _ADVICE)  # fmt: skip


def _check_minimum(st: Setup, lo: NDArray) -> None:
    d = lo.copy()
    for i, v in st.fixed.items():
        d[i] = v / st.acc.scale
    # strict (rounding apart): a minimum box within the solver's tolerance above C left the
    # cone program without interior and the solver reported a bare "infeasible"
    limit = 1 + 8 * np.finfo(float).eps
    if st.acc.per_axis:
        worst = st.problem.worst_blocks(d * st.acc.scale)[0].ravel()
    else:  # only the rows whose upper bound exceeds the limit can
        rows = candidates(st.problem, d, st.acc.scale, limit)
        worst = np.zeros(len(st.M))
        worst[rows] = worst_of(st.problem, d, rows, st.acc.scale)[0]
    if worst.max() > limit:
        B = st.acc.block_count
        k, b = divmod(int(np.argmax(worst)), B)
        label = st.problem.poses.labels[k]
        acc = st.acc
        C, which = (acc.bound[b], acc.labels[b]) if acc.blocks is not None else (acc.scale, "")
        shares = budget_shares(st, d, k * B + b)
        raise InfeasibleToleranceError(worst[k * B + b] * C, label, C, which, shares)


def _influence(st, M, z, poses, grad=None, top=None) -> Influence:
    """Pose gains from the multipliers; bound gains by the same Lagrangian reasoning.

    ``grad`` is ``Σ_m λ_m ∂g_m/∂z`` over every active (pose, corner) constraint: a binding
    bound's gain per relative relaxation is ``w_j - z_j grad_j`` (stationarity of the
    Lagrangian), so the pose and bound gains add up to ``Σ w``.  ``top`` is the most binding
    row and its corner (the rows are scaled alike by the final shrink), else found here."""
    _, q, corner = top_row(st.problem, z, st.acc.scale, ()) if top is None else (0, *top)
    parts = M[q] * (corner * z)  # (n, l): contribution vectors a_j s_j z_j
    if st.acc.per_axis:  # the requirement at the pose is its worst row's |·| alone
        row = int(np.argmax(np.abs(M[q]) @ z))
        parts = parts[row : row + 1]
    e = parts.sum(axis=1)
    contrib = 100.0 * (parts.T @ e) / float(e @ e) if e @ e > 0 else np.zeros_like(z)
    # a binding bound's gain follows from the stationarity of the box variable: the gain of
    # relaxing it equals the net marginal value w_j - Σ_k (pose gain share) at that variable
    w = st.weights
    share = (parts.T @ e) / float(e @ e) if e @ e > 0 else np.zeros_like(z)
    net = w - poses.sum() * share if grad is None else w - z * np.asarray(grad)
    lo_bind = np.isclose(z * st.acc.scale, st.lo, rtol=1e-6) & (st.lo > 0)
    hi_bind = np.isfinite(st.hi) & np.isclose(z * st.acc.scale, st.hi, rtol=1e-6)
    low = np.where(lo_bind, np.minimum(net, 0.0), 0.0)
    up = np.where(hi_bind, np.maximum(net, 0.0), 0.0)
    return Influence(frozen(poses), frozen(low), frozen(up), frozen(contrib))


