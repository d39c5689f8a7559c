"""Orthogonal 3R case study (Caro, Bennis & Wenger 2005, sec. 5.2, eq. 15, fig. 14).

Checks the analytic Jacobian of eq. 15, computes every inverse-kinematic
solution at the five points of the path, and minimises RI2 over the four
dimensions.  Uses only mechtol's public API.
"""

from __future__ import annotations

import itertools

import numpy as np

from mechtol import (
    ChainMechanism,
    MDHRow,
    Poses,
    SerialChain,
    UnreachableTargetError,
    check_jacobian,
    robust_dimensions,
    sensitivity,
    stacked_robustness_indices,
)
from mechtol.models import orthogonal_3r, orthogonal_3r_chain, orthogonal_3r_inverse
from mechtol.reproduction import CaseReport, compare_claim, info

NAME = "3r"
TITLE = "Orthogonal 3R: robust dimensioning (Caro et al. 2005, sec. 5.2)"
REFERENCE = "Caro, Bennis & Wenger, J. Mech. Des. 127 (2005) 86-94, sec. 5.2, eq. 15"

#: Points P1..P5 of the path (sec. 5.2).
POINTS = np.array([(1, 1, 1), (2, -2, 3), (5, 6, 2), (-1, -4, 3), (2, 3, 5)], dtype=float)
#: The robust design the paper reports: d2, r2, d3, d4 (sec. 5.2).
PAPER_DESIGN = (1.75, 2.5, 3.25, 2.5)
DIMENSIONS = ("d2", "r2", "d3", "d4")
BOUNDS = ((0.5, 5.0),) * 4


def eq15(theta1: np.ndarray, theta2: np.ndarray) -> np.ndarray:
    """The Jacobian printed as eq. 15 (columns δd2, δr2, δd3), shape ``(k, 3, 3)``."""
    c1, s1, c2, s2 = np.cos(theta1), np.sin(theta1), np.cos(theta2), np.sin(theta2)
    z = np.zeros_like(c1)
    return np.stack(
        [
            np.stack([c1, -s1, c1 * c2], -1),
            np.stack([s1, c1, s1 * c2], -1),
            np.stack([z, z, -s2], -1),
        ],
        -2,
    )


def postures(design, points=POINTS) -> list[np.ndarray]:
    """Every inverse-kinematic solution at each point (raises if one is unreachable)."""
    return [
        orthogonal_3r_inverse(*design, p, index=i, measure_distance=False)
        for i, p in enumerate(points)
    ]


def ri2_all_postures(design, points=POINTS) -> np.ndarray:
    """Global RI2 for every combination of postures, shape ``(combinations,)``."""
    sols = postures(design, points)
    arm = ChainMechanism(
        orthogonal_3r_chain(*design),
        {"d2": "d2", "r2": "r2", "d3": "d3"},
        Poses(np.concatenate(sols)),
    )
    # one batched analysis for every posture of every point, then split per point
    per_point = np.split(sensitivity(arm).jacobians, np.cumsum([len(S) for S in sols])[:-1])
    combos = np.array(list(itertools.product(*[range(len(S)) for S in sols])))
    J = np.stack([per_point[i][combos[:, i]] for i in range(len(points))], axis=1)
    return stacked_robustness_indices(J)[1]


def ri2_best(design) -> float:
    """RI2 with the designer's best choice of posture at each point."""
    return float(ri2_all_postures(design).min())


def _sign_note(err: UnreachableTargetError) -> str:
    """Is the point out of reach whatever the signs of α2 and α3?  (A numerical check.)"""
    d2, r2, d3, d4 = PAPER_DESIGN
    dists = []
    for a2, a3 in itertools.product((-np.pi / 2, np.pi / 2), repeat=2):
        chain = SerialChain(
            (
                MDHRow("1"),
                MDHRow("2", alpha=a2, d=d2, r=r2),
                MDHRow("3", alpha=a3, d=d3),
                MDHRow("4", d=d4, kind="fixed"),
            )
        )
        dists.append(chain.reach_distance(POINTS[err.index], starts=12))
    return (
        f"P{err.index + 1} is {min(dists):.4f} to {max(dists):.4f} out of reach "
        "for the four sign choices of α2, α3 = ±90°"
    )


def reproduce() -> CaseReport:
    """Run the 3R study and report every finding about the published design."""
    rows = []
    reach_ok, unreachable = [], None
    counts = []
    for i, p in enumerate(POINTS):
        try:
            counts.append(len(orthogonal_3r_inverse(*PAPER_DESIGN, p, index=i)))
            reach_ok.append(i)
        except UnreachableTargetError as err:
            counts.append(0)
            unreachable = unreachable or err
    arm = orthogonal_3r(*PAPER_DESIGN, POINTS[reach_ok])
    chk = check_jacobian(arm)
    q = arm.poses.values
    e15 = float(np.abs(sensitivity(arm).jacobians - eq15(q[:, 0], q[:, 1])).max())
    rows.append(
        compare_claim(
            "eq. 15 = analytic J = finite differences",
            "eq. 15",
            f"|analytic - eq. 15| = {e15:.1e}; |analytic - central FD| = {chk.max_abs_error:.1e}",
            e15 < 1e-12 and chk.passed,
            source="sec. 5.2, eq. 15",
            note="modified DH: α2 = -90°, α3 = 90°, E at d4 along x3",
        )
    )
    rows.append(
        compare_claim(
            "paper design (1.75, 2.5, 3.25, 2.5) reaches P1..P5",
            "yes (implied)",
            "yes" if unreachable is None else str(unreachable),
            unreachable is None,
            source="sec. 5.2",
            value=None if unreachable is None else unreachable.distance,
            note="" if unreachable is None else _sign_note(unreachable),
        )
    )
    rows.append(
        info(
            "IK solutions of the paper design per point",
            ", ".join(f"P{i + 1}: {c}" for i, c in enumerate(counts)),
            source="sec. 5.2",
        )
    )
    sub = POINTS[reach_ok]
    r_sub = ri2_all_postures(PAPER_DESIGN, sub)
    rows.append(
        compare_claim(
            "paper design minimises RI2",
            "yes",
            f"no: over the {len(sub)} reachable points RI2 = "
            f"{r_sub.min():.4f} to {r_sub.max():.4f} "
            f"(postures), above the bound √{len(sub)} = {np.sqrt(len(sub)):.4f}",
            bool(np.isclose(r_sub.min(), np.sqrt(len(sub)), atol=1e-9)) and unreachable is None,
            source="sec. 5.2",
            value=float(r_sub.min()),
            note="RI2 = √(n + |Σ cos θ2i|) exactly, so the bound is √n",
        )
    )
    opt = robust_dimensions(
        ri2_best, BOUNDS, names=DIMENSIONS, starts=6, rng=1, method="Nelder-Mead", set_rtol=1e-8
    )
    rows.append(
        compare_claim(
            "RI2 minimiser is unique",
            "one design reported",
            f"{'unique' if opt.unique else 'not unique'}: {len(opt.optimal_set)} distinct designs "
            f"with RI2 = {opt.minimum:.6f} (√5 = {np.sqrt(5):.6f})",
            opt.unique,
            source="sec. 5.2",
            value=opt.minimum,
            note="optimum is the 3-dimensional family Σ cos θ2i = 0 over (d2, r2, d3, d4)",
        )
    )
    x = opt.x
    rows.append(
        info(
            "a robust design found by mechtol (d2, r2, d3, d4)",
            ", ".join(f"{v:.4f}" for v in x),
            value=opt.index,
            note=f"RI2 = {opt.index:.6f}; reaches all five points",
        )
    )
    best = int(np.argmin(r_sub))
    combo = list(itertools.product(*[range(c) for c in np.array(counts)[reach_ok]]))[best]
    s = sensitivity(
        orthogonal_3r(*PAPER_DESIGN, sub, postures=combo, labels=[f"P{i + 1}" for i in reach_ok])
    )
    mr = s.poses.labels[s.most_restrictive_pose]
    rows.append(
        compare_claim(
            "most restrictive ellipsoid (paper design, least-RI2 postures)",
            "P1",
            mr,
            mr == "P1",
            source="sec. 5.2, fig. 15",
            note="P1 is most restrictive only for postures using its second IK solution",
        )
    )
    swap = (PAPER_DESIGN[1], PAPER_DESIGN[0], PAPER_DESIGN[2], PAPER_DESIGN[3])
    rows.append(
        info(
            "d2 ↔ r2 swapped (2.5, 1.75, 3.25, 2.5)",
            f"reaches all points, RI2 = {ri2_best(swap):.5f}",
            note="a possible mislabelling in the paper; a guess, not a finding",
        )
    )
    return CaseReport(NAME, TITLE, REFERENCE, tuple(rows), {"opt": opt})


def figures(report: CaseReport, out_dir) -> list:
    """The 3R study has no figure to reproduce here (figs 15-17 belong to tolerance synthesis)."""
    return []
