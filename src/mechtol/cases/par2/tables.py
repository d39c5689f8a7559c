"""PAR2, sec. 4: eq. 18's eigenvalues, eq. 26's floor, Tables 2 and 3, volumes, ΔC_mean.

Part of the ``par2`` case; uses only mechtol's public API.  Eq. 18 is built from the real
link directions (``par2_jy``, eq. 17).  The posture of Table 2 is not printed: it is searched
along the postures where eq. 18 has the printed eigenvalues (a curve, with one symmetric
posture), and the four angles of the printed matrix that reproduce Table 2 best are recovered
by a fit (``docs/derivations/par2_table2_angles.py``).
"""

from __future__ import annotations

from dataclasses import replace
from functools import lru_cache

import numpy as np
from scipy.optimize import brentq

from mechtol import InputError, synthesize_tolerances
from mechtol.design.dimensioning import forked_map
from mechtol.models import (
    PAR2_JOINT_RANGES,
    par2_circle_fkm,
    par2_closed_loop_jacobian,
    par2_jy,
    par2_jy_eq18,
    par2_kappa,
    par2_link_directions,
)
from mechtol.reproduction import Comparison, below, compare_claim, compare_number, explained, info

from .constants import (
    ACCURACY,
    BRANCH_NAMES,
    DC_MEAN,
    ELBOW,
    FLOOR,
    K1,
    K2,
    LAMBDA,
    MIN_TOL,
    PCT_D,
    PCT_LB,
    TABLE2_SIGNED,
    TABLE3_D,
    TABLE3_FIRST,
    TABLE3_LB,
    Y,
)

C = ACCURACY
#: (q1, q2, ψ1, ψ2) (rad) fitted so that Caro-TB on Ŝ gives Table 2
#: (docs/derivations/par2_table2_angles.py; not a posture of the sec. 3 joint ranges).
FIT_ANGLES = np.array([0.14146071, 3.11181256, 2.56393084, 5.76269988])
REDUCE_LB, REDUCE_D = ("Lb1", "Lb2"), ("D1", "D2")
NAMES = BRANCH_NAMES


FIT_RTOL = 0.01  # a fit "gives" a table when every entry is within 1 % (see _fit_row)


def _lam(q: np.ndarray) -> np.ndarray:
    """Eigenvalues (ascending) of J_y J_yᵀ, eq. 18 from the real link directions."""
    J = par2_jy(q, Y)
    return np.linalg.eigvalsh(J @ np.swapaxes(J, 1, 2))


def _crossing(q2: float, q1: float) -> float:
    return float(_lam(np.array([[q1, q2]]))[0, 0] - LAMBDA[0])


@lru_cache(maxsize=1)
def eigenvalue_family(n: int = 31) -> np.ndarray:
    """Postures of the sec. 3 joint ranges where eq. 18 has the printed eigenvalues (a curve):
    for each of ``n`` values of q1, the q2 where the smaller eigenvalue crosses 0.5607 (the
    larger is 8 minus it)."""
    (a1, b1), (a2, b2) = PAR2_JOINT_RANGES
    g2 = np.linspace(a2, b2, 121)
    out = []
    for q1 in np.linspace(a1, b1, n):
        v = _lam(np.column_stack([np.full_like(g2, q1), g2]))[:, 0] - LAMBDA[0]
        cross = np.isfinite(v[:-1]) & np.isfinite(v[1:]) & (np.sign(v[:-1]) != np.sign(v[1:]))
        for i in np.flatnonzero(cross):
            out.append((q1, brentq(_crossing, g2[i], g2[i + 1], args=(q1,), xtol=1e-13)))
    return np.array(out)


@lru_cache(maxsize=1)
def symmetric_posture() -> np.ndarray:
    """The symmetric posture of the family (q2 = 3π - q1, so x_C = 0), shape (1, 2)."""

    def f(q1: float) -> float:
        return float(_lam(np.array([[q1, 3 * np.pi - q1]]))[0, 0] - LAMBDA[0])

    (a1, b1), _ = PAR2_JOINT_RANGES
    g = np.linspace(a1, b1, 121)
    v = np.array([f(t) for t in g])
    i = int(np.flatnonzero(np.isfinite(v[:-1]) & np.isfinite(v[1:]) & (v[:-1] * v[1:] < 0))[0])
    q1 = brentq(f, g[i], g[i + 1], xtol=1e-14)
    return np.array([[q1, 3 * np.pi - q1]])


def _paper_box(J: np.ndarray, method: str = "caro-modified", reduce=(), floor=FLOOR) -> np.ndarray:
    # a raw Jacobian names its variables x1..x8
    opts: dict[str, object] = {} if method == "caro" else {"floor": floor}
    if reduce:
        opts |= {"reduce": tuple(f"x{NAMES.index(n) + 1}" for n in reduce), "K1": K1}
    box = synthesize_tolerances(J, C, method=method, options=opts, minimum=MIN_TOL)
    return box.tolerances * 1e6


def _dev(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max())


def _fmt(v: np.ndarray) -> str:
    return " ".join(f"{x:.4f}" for x in v)


SAMPLES = 20_000  # uniform samples of a box for ΔC_mean (the same at every posture)


def _mean_error(J: np.ndarray, box_um: np.ndarray) -> tuple[float, float]:
    """Mean position error (µm) over the postures and uniform samples of the box, and the
    Monte Carlo standard error of that mean."""
    u = np.random.default_rng(0).uniform(-1, 1, (SAMPLES, box_um.size)) * box_um
    per_sample = np.linalg.norm(np.einsum("kij,sj->ksi", J, u), axis=2).mean(axis=0)
    return float(per_sample.mean()), float(per_sample.std(ddof=1) / np.sqrt(SAMPLES))


def _fit_row(quantity: str, printed: np.ndarray, mine: np.ndarray, possible: str) -> Comparison:
    """A box computed at the fitted angles: ``explained`` when every entry is within 1 %
    (the paper's own boxes are not converged to better: Table 2's four ±x entries, equal at
    every posture, spread 0.45 %)."""
    rel = float(np.max(np.abs(mine - printed) / printed))
    return explained(
        compare_claim(
            quantity,
            _fmt(printed),
            _fmt(mine),
            rel <= FIT_RTOL,
            source="sec. 4, Tables 2-3",
            value=_dev(mine, printed),
            unit="µm",
        ),
        assumption="the four angles fitted to Table 2",
        possible=False,
        why=possible,
        why_differs=f"{_dev(mine, printed):.4f} µm ({rel:.1%}) off",
    )


def _fit_possibility() -> str:
    """Can the fitted columns be real link directions? Their La columns as arm directions,
    whether the loop closes there (the two-circle model), and where the Lb columns point
    beside the forearms of the symmetric posture."""
    J = par2_jy_eq18(FIT_ANGLES)[0]
    (a1, b1), (a2, b2) = PAR2_JOINT_RANGES
    out, cands = [], []
    for col, name, (lo, hi) in ((J[:, 1], "q1", (a1, b1)), (J[:, 5], "q2", (a2, b2))):
        cand = sorted(np.mod(np.arctan2(s * col[1], s * col[0]), 2 * np.pi) for s in (1, -1))
        cands.append(cand)
        inside = [c for c in cand if lo <= c <= hi]
        txt = " or ".join(f"{np.degrees(c):.1f}°" for c in cand)
        out.append(
            f"{name} = {txt}"
            + ("" if inside else f" (outside {np.degrees(lo):.0f}°-{np.degrees(hi):.0f}°)")
        )
    pairs = np.array([[a, b] for a in cands[0] for b in cands[1]])
    closes = np.isfinite(par2_circle_fkm(pairs, Y)).all(axis=1)
    apart = [_line_angle(J[:, [2, 6]], par2_link_directions(p[None], Y)[0][:, [2, 6]])
             for p in pairs[closes]]  # fmt: skip
    where = ("the loop closes at none of them" if not closes.any() else
             f"where the loop closes with those arms ({', '.join(_deg(p) for p in pairs[closes])}"
             f"; not at {', '.join(_deg(p) for p in pairs[~closes]) or 'none'}) the forearms "
             f"lie {min(apart):.0f}° or more from its Lb columns: no posture has its columns")
    T = par2_link_directions(symmetric_posture(), Y)[0]
    own = _line_angle(J[:, [2, 6]], T[:, [2, 6]], each=True)
    swap = _line_angle(J[:, [2, 6]], T[:, [6, 2]], each=True)
    return (f"as link directions its La columns need {', '.join(out)}; {where}. Beside the "
            f"symmetric posture's forearms its Lb1 and Lb2 columns lie {swap[0]:.0f}° and "
            f"{swap[1]:.0f}° from the other branch's (Lb2, Lb1) lines, {own[0]:.0f}° and "
            f"{own[1]:.0f}° from their own: the fit exchanges the forearms' columns")


def _line_angle(A: np.ndarray, B: np.ndarray, each: bool = False):
    """Angles (°) between the lines of the columns of ``A`` and ``B`` (sign-free): each
    pair, or the larger of them."""
    c = np.clip(np.abs(np.sum(A * B, axis=0)) / np.linalg.norm(A, axis=0)
                / np.linalg.norm(B, axis=0), 0.0, 1.0)  # fmt: skip
    angles = np.degrees(np.arccos(c))
    return angles if each else float(angles.max())


def _signs_row(J: np.ndarray) -> Comparison:
    """Table 2's signs, sign(V) of the worst corner (V the leading right singular vector),
    against those of the fitted matrix: the fit matches the magnitudes, not the signs."""
    V = np.linalg.svd(J)[2][0]
    fit, printed = np.sign(V), np.sign(TABLE2_SIGNED)
    same = bool(np.all(fit == printed) or np.all(fit == -printed))

    def text(v) -> str:
        return "(" + ",".join("+" if x > 0 else "−" for x in v) + ")"

    differ = [NAMES[i] for i in np.flatnonzero(fit != printed * (1 if fit[0] == printed[0]
                                                                   else -1))]  # fmt: skip
    return compare_claim(
        "Table 2's signs, sign(V), at the recovered angles (q1, q2, ψ1, ψ2)",
        text(printed),
        text(fit if fit[0] == printed[0] else -fit),
        same,
        source="sec. 4, Table 2",
        note="" if same else f"the fit gives Table 2's magnitudes but not its signs: "
        f"{', '.join(differ)} differ (sign(V) up to a global sign)",
    )


def _deg(q) -> str:
    return "(" + ", ".join(f"{np.degrees(v):.1f}°" for v in q) + ")"


def rows(J_closed: np.ndarray, Q: np.ndarray) -> tuple[list[Comparison], dict[str, object]]:
    """Rows for sec. 4 (``J_closed``: the closed-loop Jacobians at the 13 postures ``Q``)."""
    out: list[Comparison] = []
    floor26 = C**2 / (K2 * float(Y @ Y))
    out.append(
        compare_number(
            "eigenvalue floor λ̂ of eq. 26 (K2 = 0.03, sec. 4 nominal lengths)",
            "0.1021",
            floor26,
            source="sec. 4, eqs 25-26",
            why_differs=f"C²/(K2‖Ŷ‖²) = {floor26:.3g} in any length unit; the printed floor "
            "is used for Tables 2-3",
        )
    )
    out.extend(_eigen_rows())
    out.extend(_search_rows())
    J_fit = par2_jy_eq18(FIT_ANGLES)
    lam_fit = np.linalg.eigvalsh(J_fit[0] @ J_fit[0].T)
    fit = _paper_box(J_fit)
    possible = (
        f"the fit has eigenvalues {lam_fit[0]:.4f}, {lam_fit[1]:.4f} at angles "
        + ", ".join(f"{np.degrees(a):.1f}°" for a in FIT_ANGLES)
        + f" of the printed matrix; {_fit_possibility()}"
    )
    out.append(
        _fit_row(
            "Table 2: Caro-TB on Ŝ at the recovered angles (q1, q2, ψ1, ψ2)",
            np.abs(TABLE2_SIGNED),
            fit,
            possible,
        )
    )
    out.append(_signs_row(J_fit[0]))
    x_cols = np.abs(TABLE2_SIGNED[[0, 3, 4, 7]])
    out.append(
        compare_claim(
            "Table 2 gives D1, d1, D2, d2 equal tolerances (their columns are ±x)",
            " ".join(f"{v:.4f}" for v in x_cols),
            f"Caro-TB gives equal values by symmetry (spread of the printed ones: "
            f"{np.ptp(x_cols):.4f})",
            bool(np.ptp(x_cols) < 1e-4),
            unit="µm",
            source="sec. 4, Table 2, eq. 18",
            value=float(np.ptp(x_cols)),
            note=f"the printed values spread {np.ptp(x_cols):.4f} µm: fmincon stopped short",
        )
    )
    lb_star = K1 * abs(TABLE2_SIGNED[2])
    out.append(
        info(
            "ΔLb* = K1 ΔLb = 0.7 × 1.4611",
            f"{lb_star:.4f} (printed 1.0228)",
            value=lb_star,
            unit="µm",
            source="sec. 4.1, eq. 14",
            note="arithmetic on the paper's own printed numbers (K1 and Table 2's ΔLb), not "
            "model output: info, never match (docs/reproduction.md)",
        )
    )
    pct = np.concatenate(
        [(TABLE3_LB / TABLE3_FIRST - 1) * 100, (TABLE3_D / TABLE3_FIRST - 1) * 100]
    )
    printed = np.concatenate([PCT_LB, PCT_D])
    worst_pct = float(np.abs(pct - printed).max())
    out.append(
        info(
            "Table 3's percentage columns follow from its tolerances",
            f"largest difference {worst_pct:.3f} percentage points (printed 9.68 … 13.3 %, "
            "-30 %)",
            source="Table 3",
            value=worst_pct,
            note="arithmetic on the paper's own printed tolerances, not model output (info, "
            "never match); the first-optimisation column equals Table 2 to its digits",
        )
    )
    for label, reduce, table in (
        ("Lb1, Lb2", REDUCE_LB, TABLE3_LB),
        ("D1, D2", REDUCE_D, TABLE3_D),
    ):
        out.append(
            _fit_row(
                f"Table 3, {label} reduced: Brahmia-TB (K1 = 0.7) at the recovered angles",
                table,
                _paper_box(J_fit, "brahmia", reduce),
                possible,
            )
        )
    out.extend(_closed_loop_table_rows())
    vol2 = float(np.prod(2 * TABLE3_FIRST))
    out.append(
        info(
            "volumes of the published boxes (µm⁸)",
            f"Table 2: {vol2:.4g} (Table 3's first column; {np.prod(2 * np.abs(TABLE2_SIGNED)):.4g}"
            f" from Table 2's own digits); Table 3 Lb reduced: {np.prod(2 * TABLE3_LB):.4g} "
            f"(×{np.prod(TABLE3_LB / TABLE3_FIRST):.3f}); D reduced: "
            f"{np.prod(2 * TABLE3_D):.4g} (×{np.prod(TABLE3_D / TABLE3_FIRST):.3f})",
            source="Tables 2-3",
            value=vol2,
        )
    )
    out.extend(_dc_mean_rows(J_closed, Q))
    out.extend(_eq18_rows())
    out.extend(_printed_rows())
    out.append(_sign_clash_row())
    return out, {"fit_box": fit, "family": eigenvalue_family(), "symmetric": symmetric_posture()}


def _eigen_rows() -> list[Comparison]:
    """The λ statement of sec. 4, the postures with the printed eigenvalues, and the
    closed-loop eigenvalues there."""
    qs = symmetric_posture()
    Jy = par2_jy(qs, Y)[0]
    S = Jy.T @ Jy  # eq. 21: 8 × 8, rank 2
    ev = np.linalg.eigvalsh(S)
    fam = eigenvalue_family()
    Cf = par2_circle_fkm(fam, Y)
    Cs = par2_circle_fkm(qs, Y)[0]
    T = Jy  # columns h1, u1, v1, g1, h2, u2, v2, g2
    elbows = [np.arccos(-T[:, 1] @ T[:, 2]), np.arccos(-T[:, 5] @ T[:, 6])]
    in_eq7 = all(ELBOW[0] <= e <= ELBOW[1] for e in elbows)
    Jc = par2_closed_loop_jacobian(qs, Y)[0]
    lam_c = np.linalg.eigvalsh(Jc @ Jc.T)
    zero = int(np.sum(np.abs(ev) <= 1e-12 * np.abs(ev).max()))
    return [
        compare_claim(
            "each cylindroid of eq. 23 has two infinite principal axes",
            "two", f"{zero} (rank S = {8 - zero} of 8: one infinite axis per zero eigenvalue)",
            zero == 2, source="sec. 4, eq. 23", value=float(zero),
            note="the appendix's own count is n − r = 6 (after eq. 24); sec. 4 itself lists "
            "λ1 … λ6 = 0",
        ),
        compare_claim(
            "the eigenvalues of S = J_yᵀJ_y (eq. 21): λ1 = … = λ7 = 0.5607, λ8 = 7.4393",
            "λ1…λ7 = 0.5607, λ8 = 7.4393 (7 × 0.5607 + 7.4393 = 11.364)",
            f"rank 2 (8 unit columns): six zeros (each {below(abs(ev[:6]).max())}), "
            f"λ7 + λ8 = tr S = {np.trace(S):.6f}",
            False,
            source="sec. 4 (eq. 21-23)",
            value=float(np.trace(S)),
            note="seven equal eigenvalues would need tr S = 11.364; the same paragraph says "
            "rank 2 with six zeros, and λ̂1…λ̂6 = 0.1021 is the floor on six of them: "
            "λ7 = 0.5607 is meant",
        ),
        explained(
            compare_claim(
                "eq. 18 (real link directions) has the printed eigenvalues 0.5607, 7.4393",
                "0.5607, 7.4393 (posture P1 of fig. 7, not given)",
                f"on a curve of {len(fam)} postures (q1 = {fam[0, 0]:.3f}…{fam[-1, 0]:.3f}, "
                f"q2 = {fam[0, 1]:.3f}…{fam[-1, 1]:.3f} rad; C from ({Cf[0, 0]:.3f}, "
                f"{Cf[0, 1]:.3f}) to ({Cf[-1, 0]:.3f}, {Cf[-1, 1]:.3f}) m); symmetric one "
                f"q = ({qs[0, 0]:.4f}, {qs[0, 1]:.4f}) rad, C = ({abs(Cs[0]):.4f}, {Cs[1]:.4f}) m",
                True,
                source="sec. 4, eq. 18",
                value=float(Cs[1]),
                unit="m",
            ),
            assumption="a posture solved for the printed eigenvalues",
            possible=True,
            why=f"inside the sec. 3 joint ranges, κ_J = {par2_kappa(qs, Y)[0]:.2f}, elbow "
            f"angles {np.degrees(elbows[0]):.1f}° "
            + ("(inside eq. 7's 30-165°)" if in_eq7 else "(outside eq. 7's 30-165°)"),
        ),
        info(
            "closed-loop eigenvalues of J Jᵀ at that symmetric posture",
            f"{lam_c[0]:.4f}, {lam_c[1]:.4f} (eq. 18: 0.5607, 7.4393)",
            source="sec. 4; docs/par2.md, correction 2",
            value=float(lam_c[0]),
            note="the physical sensitivity is larger: boxes designed on eq. 18 break C",
        ),
    ]


def _search_rows() -> list[Comparison]:
    """The paper method on eq. 18 at the symmetric posture, and along the whole curve."""
    qs = symmetric_posture()
    Jy = par2_jy(qs, Y)
    t2 = np.abs(TABLE2_SIGNED)
    plain = _paper_box(Jy, "caro")
    floored = _paper_box(Jy)
    fam = eigenvalue_family()
    # 31 independent SLSQP syntheses: two processes, the same boxes in the same order
    boxes = np.array(forked_map(lambda q: _paper_box(par2_jy(q[None], Y)), list(fam), 2))
    devs = np.abs(boxes - t2).max(axis=1)
    i = int(np.argmin(devs))
    rows = []
    for label, box in (("without a floor (Caro-TB on S)", plain),
                       ("with the printed floor 0.1021 (Caro-TB on Ŝ)", floored)):  # fmt: skip
        rows.append(_box_claim(
            f"Table 2: paper method on eq. 18 at the symmetric posture, {label}", t2, box,
            "sec. 4, Table 2", "La gets the largest tolerance, Table 2 gives it to Lb",
        ))  # fmt: skip
    rows.append(
        compare_claim(
            "Table 2: Caro-TB on Ŝ along the postures with the printed eigenvalues",
            _fmt(t2),
            _fmt(boxes[i]) + f" at q = ({fam[i, 0]:.3f}, {fam[i, 1]:.3f}) rad",
            bool(devs[i] < 5e-5),
            unit="µm",
            source="sec. 4, Table 2",
            value=float(devs[i]),
            note=f"closest of {len(fam)} postures sampled along the curve: {devs.min():.3f} "
            f"to {devs.max():.3f} µm off (the symmetric posture, also on it, "
            f"{np.abs(floored - t2).max():.4f} µm: rows above); no posture of the joint "
            "ranges gives Table 2",
        )
    )
    return rows


def _closed_loop_table_rows() -> list[Comparison]:
    """Tables 2 and 3 by the paper's methods on the closed-loop Jacobian at the symmetric
    posture."""
    Jc = par2_closed_loop_jacobian(symmetric_posture(), Y)
    out = []
    for label, method, reduce, table in (
        ("Table 2 (Caro-TB on Ŝ)", "caro-modified", (), np.abs(TABLE2_SIGNED)),
        ("Table 3, Lb1, Lb2 reduced (Brahmia-TB)", "brahmia", REDUCE_LB, TABLE3_LB),
        ("Table 3, D1, D2 reduced (Brahmia-TB)", "brahmia", REDUCE_D, TABLE3_D),
    ):
        try:
            box = _paper_box(Jc, method, reduce)
        except InputError:  # K1 times the first box is below the 0.5 µm minimum
            first = _paper_box(Jc)[NAMES.index(reduce[0])]
            out.append(
                compare_claim(
                    f"{label} under the closed-loop model at the symmetric posture",
                    _fmt(table),
                    f"none: K1 × Δ{reduce[0]} = 0.7 × {first:.4f} = {K1 * first:.4f} µm, "
                    "below the 0.5 µm minimum",
                    False,
                    unit="µm",
                    source="sec. 4.1, Table 3",
                    value=K1 * first,
                    note="the second optimisation is infeasible under the physical model",
                )
            )
            continue
        out.append(_box_claim(
            f"{label} under the closed-loop model at the symmetric posture", table, box,
            "sec. 4, 4.1, Tables 2-3",
            "the physical sensitivity there is larger than eq. 18's, so every tolerance is smaller",
        ))  # fmt: skip
    return out


def _box_claim(quantity: str, table, box, source: str, why: str) -> Comparison:
    """A published box against mechtol's (µm): holds when every entry is within 5e-5 µm."""
    dev = _dev(box, table)
    return compare_claim(quantity, _fmt(table), _fmt(box), dev < 5e-5, unit="µm",
                         source=source, value=dev, note=f"{dev:.4f} µm off: {why}")  # fmt: skip


def _sign_clash_row() -> Comparison:
    """Eq. 18 as printed against the unit vectors of eq. 16 it is built from (eq. 17:
    columns h_i, u_i, v_i, g_i): at random angles, which entries differ."""
    a = np.random.default_rng(0).uniform(0, 2 * np.pi, (50, 4))
    q1, q2, p1, p2 = a.T
    one, zero = np.ones(50), np.zeros(50)
    eq16 = np.stack([np.stack([one, np.cos(q1), -np.cos(p1), -one, -one, np.cos(q2),
                               -np.cos(p2), one], -1),
                     np.stack([zero, -np.sin(q1), -np.sin(p1), zero, zero, -np.sin(q2),
                               -np.sin(p2), zero], -1)], 1)  # fmt: skip
    off = np.argwhere(np.any(np.abs(par2_jy_eq18(a) - eq16) > 1e-12, axis=0))
    where = ", ".join(f"{'xz'[r]} of {NAMES[c]}" for r, c in off)
    return compare_claim(
        "eq. 18's columns are eq. 16's unit vectors (eq. 17)", "the same vectors",
        f"{len(off)} entries differ in sign: {where} (eq. 18 measures branch 2's angles "
        "from −x: q → π − q)", len(off) == 0, source="sec. 4, eqs 16-18", value=len(off),
        note="the sign clash: eq. 16 has u2 = cos q2 x − sin q2 z and v2 = −cos ψ2 x − "
        "sin ψ2 z; eq. 18 prints −cos q2 and +cos ψ2 in their x entries",
    )  # fmt: skip


def _printed_rows() -> list[Comparison]:
    """Published statements that are arithmetic on the paper's own printed numbers: `info`
    (docs/reproduction.md), each with the arithmetic."""
    wider = int(np.sum(TABLE3_LB > TABLE3_FIRST))
    ratio = float(np.prod(TABLE3_LB) / np.prod(TABLE3_FIRST))
    d_i, dd_i = float(Y[0]), float(Y[3])
    c_mm = C * 1e3
    return [
        info("nominal D_i = 0.275 m, d_i = 0.055 m (sec. 4) against Table 1's D − d",
             f"2 (D_i − d_i) = {2 * (d_i - dd_i):.3f} m = Table 1's D − d = 0.440 m", unit="m",
             source="sec. 4, eq. 17; Table 1", value=d_i,
             note="D = 2 D_i, d = 2 d_i: the printed lengths agree (arithmetic, info)"),
        info("Y_r² = (0.01)² = 0.0001 (eq. 25)",
             f"C = 10 µm = {c_mm:g} mm: C² = {c_mm**2:g} mm²", source="sec. 4, eq. 25",
             value=c_mm**2,
             note="the imposed ‖δf‖² in mm²; eq. 26's floor is unit-free in it (λ̂ row)"),
        info("0.7 ≤ K1 ≤ 0.9 (eq. 14), K1 = 0.7 for Table 3",
             f"K1 = {K1:g}: the lower end of the range", source="sec. 4, eq. 14 and after it",
             value=K1, note="the paper's own choice; mechtol uses it for Brahmia-TB"),
        info("wider tolerances for 6 of the 8 parameters (75 %), Lb1 and Lb2 reduced",
             f"{wider} of 8 entries of Table 3 above the first optimisation's; the box's "
             f"volume is {ratio:.3f} of it", source="sec. 5", value=ratio,
             note="arithmetic on Table 3: the count holds, yet the box is smaller in volume "
             "(the two reduced tolerances weigh more)"),
    ]  # fmt: skip


def _eq18_rows() -> list[Comparison]:
    """The printed boxes under the paper's own model, eq. 18 at the symmetric posture (one
    with the printed eigenvalues; the paper's is not given): every corner (2⁸) of each,
    against "the position error is always less than or equal to 10 µm" (sec. 4.2, Fig. 11;
    sec. 4)."""
    import itertools

    J = par2_jy(symmetric_posture(), Y)[0]
    corners = np.array(list(itertools.product([-1.0, 1.0], repeat=8)))
    out = []
    for label, box, source in (
        ("Table 2 box", np.abs(TABLE2_SIGNED), "sec. 4"),
        ("Table 3 box, Lb1, Lb2 reduced", TABLE3_LB, "sec. 4.2, Fig. 11"),
        ("Table 3 box, D1, D2 reduced", TABLE3_D, "sec. 4.2, Fig. 11"),
    ):
        worst = float(np.linalg.norm((corners * box) @ J.T, axis=1).max())
        ok = worst <= C * 1e6
        out.append(compare_claim(
            f"{label}: error ≤ 10 µm under eq. 18 at the symmetric posture", "≤ 10 µm",
            f"{worst:.4f} µm at its worst corner", ok, unit="µm", source=source, value=worst,
            note="" if ok else f"{worst / (C * 1e6) - 1:.2%} above C in the paper's own model "
            "at the symmetric posture, one with the printed eigenvalues (the paper does not "
            "give its posture; mechtol's Caro-TB there, with or without the printed floor, "
            "stays within 10 µm)",
        ))  # fmt: skip
    return out


def _truncated() -> str:
    """How Table 3 writes its percentage columns: how many of the entries whose truncation
    and rounding differ are truncated."""
    pct = np.concatenate([TABLE3_LB / TABLE3_FIRST, TABLE3_D / TABLE3_FIRST]) * 100 - 100
    printed = np.concatenate([PCT_LB, PCT_D])
    trunc, rounded = np.trunc(pct * 100) / 100, np.round(pct, 2)
    differ = np.abs(trunc - rounded) > 1e-9
    cut = int(np.sum(differ & (np.abs(printed - trunc) < 1e-9)))
    return (f"{cut} of the {int(differ.sum())} entries of Table 3's percentage columns whose "
            "truncation and rounding differ")


def _dc_mean_rows(J_closed: np.ndarray, Q: np.ndarray) -> list[Comparison]:
    dc = [float(v) for v in DC_MEAN]
    own = "arithmetic on the paper's own printed ΔC_mean values, not model output (info)"
    lb, d = (dc[1] / dc[0] - 1) * 100, (dc[2] / dc[0] - 1) * 100
    out = [
        info("ΔC_mean change, Lb1 and Lb2 reduced (printed ΔC_mean values)",
             f"{lb:.3f} % (printed -13.93)", unit="%", source="sec. 4.2, Table 3", value=lb,
             note=f"{own}; the paper truncates -13.936 %, as it does {_truncated()}"),
        info("ΔC_mean change, D1 and D2 reduced (printed ΔC_mean values)",
             f"{d:.3f} % (printed 10.07)", unit="%", source="sec. 4.2, Table 3", value=d,
             note=own),
    ]  # fmt: skip
    why = (
        "only the direction of the change agrees; the size does not, and cannot be "
        "compared: the paper's 13 postures and its sampling are not given (mean error over "
        "uniform samples of the box at mechtol's 13 postures)"
    )
    for model, J in (("eq. 18", par2_jy(Q, Y)), ("closed loop", J_closed)):
        m, se = zip(*(_mean_error(J, b) for b in (TABLE3_FIRST, TABLE3_LB, TABLE3_D)))
        if model == "eq. 18":  # the printed values themselves, in the paper's own model
            for label, k in (("first optimisation", 0), ("Lb1, Lb2 reduced", 1),
                             ("D1, D2 reduced", 2)):  # fmt: skip
                r = compare_number(
                    f"ΔC_mean of Table 3's box, {label} (eq. 18, 13 postures)", DC_MEAN[k],
                    m[k], unit="µm", source="sec. 4.2, Table 3", why_differs=why,
                )  # fmt: skip
                # a Monte Carlo mean: printed to its precision, not to the paper's 9 decimals
                out.append(replace(r, mechtol=f"{m[k]:.4f}", note=f"{r.note}; {SAMPLES} "
                                   f"samples: standard error {se[k]:.4f} µm"))  # fmt: skip
        for label, k, paper in (("Lb1, Lb2 reduced", 1, "-13.93"), ("D1, D2 reduced", 2, "10.07")):
            ch = (m[k] / m[0] - 1) * 100
            out.append(
                compare_number(
                    f"ΔC_mean change at the 13 postures ({model}), {label}",
                    paper,
                    ch,
                    unit="%",
                    source="sec. 4.2, Table 3, figs 9-10",
                    why_differs=f"{m[0]:.4f} → {m[k]:.4f} µm; " + why,
                    extra_digits=0,
                )
            )
    return out
