"""PAR2, secs 2.3 and 3: the workspace area (eqs 6-8), Table 1 and the Pareto front.

Part of the ``par2`` case; uses only mechtol's public API.  The readings compared here are
listed in docs/par2.md.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from mechtol import epsilon_constraint, pareto_front
from mechtol.design.dimensioning import forked_map
from mechtol.models import par2_sw_eq6, par2_workspace
from mechtol.reproduction import Comparison, compare_claim, compare_number, info

from .constants import BOUNDS, KAPPA_MAX, TABLE1

NAMES = ("D-d", "La", "Lb")
GRID = 40  # joint cells per axis in the optimisation (the area is within 1 % of n = 400)
EPSILONS = (1.5, 2.0, 2.5, 3.0, 4.0, 6.0)
TABLE1_DESIGN = tuple(float(v) for v in TABLE1[:3])


@lru_cache(maxsize=4096)
def _ws(x: tuple[float, ...]):
    return par2_workspace(*x, n=GRID)


def _area(x) -> float:
    return _ws(tuple(float(v) for v in x)).area


def _max_kappa(x) -> float:
    return _ws(tuple(float(v) for v in x)).max_kappa


def _design_text(x, value: float) -> str:
    return f"D-d = {x[0]:.3f}, La = {x[1]:.3f}, Lb = {x[2]:.3f} m; S_w = {value:.4f} m²"


def rows() -> tuple[list[Comparison], dict[str, object]]:
    """Rows for the workspace and Table 1, and the data of the figures."""
    out: list[Comparison] = []
    why = "eq. 8 depends on q1 too, which eq. 7 leaves open (docs/par2.md)"
    for reading in ("no-offset", "q1-min", "q1-max", "extremes"):
        out.append(
            compare_number(
                f"S_w of eqs 6-8 at Table 1's dimensions, reading '{reading}'",
                TABLE1[3],
                par2_sw_eq6(*TABLE1_DESIGN, reading),
                unit="m²",
                source="sec. 2.3, eqs 6-8; Table 1",
                why_differs=why,
            )
        )
    ws = par2_workspace(*TABLE1_DESIGN, n=160)
    ws5 = par2_workspace(*TABLE1_DESIGN, n=160, kappa_max=KAPPA_MAX)
    out.append(
        compare_number(
            "S_w swept by C over the joint ranges, elbow and θ limits (numerical)",
            TABLE1[3],
            ws.area,
            unit="m²",
            source="secs 2.3 and 3; Table 1",
            why_differs=f"the reachable area is {ws.area / float(TABLE1[3]):.2f} of Table 1's; "
            f"{ws5.area:.4f} m² "
            "of it has κ_J ≤ 5",
        )
    )
    out.append(
        compare_claim(
            "Table 1's design meets κ_J ≤ 5 over its workspace",
            "κ_J ≤ 5",
            f"max κ_J = {ws.max_kappa:.2f} over the eq. 7 workspace (the n = 160 grid's "
            "largest, below the maximum between cells)",
            ws.max_kappa <= KAPPA_MAX,
            source="sec. 3",
            value=ws.max_kappa,
            note=f"κ_J ≤ 5 holds on {ws5.area / ws.area:.1%} of it",
        )
    )
    out += _bounds_rows()
    jobs = [(label, crit) for label in BOUNDS for crit in _CRITERIA]
    # four ε-constraint problems and the front, independent: two processes, same results
    front, *solved = forked_map(_solve, [None, *jobs], 2)  # the longest first
    designs = dict(zip(jobs, solved))
    for (label, crit), d in designs.items():
        at = ", ".join(d.at_bounds) or "none"
        out.append(
            compare_claim(
                f"ε-constraint optimum, {crit}, max κ_J ≤ 5, bounds of the {label}",
                "D-d = 0.440, La = 0.400, Lb = 0.600 m; S_w = 0.7477 m²",
                _design_text(d.x, d.objective),
                bool(np.allclose(d.x, TABLE1_DESIGN, atol=5e-4)),
                source="sec. 3; Table 1",
                value=float(d.objective),
                unit="m²",
                note=f"variables at a bound: {at}; the area grows with the links "
                "until κ_J or a bound stops it",
            )
        )
    out.append(
        info(
            "Pareto front: numerical S_w against the bound on max κ_J",
            "; ".join(f"κ ≤ {e:g}: {s:.3f}" for e, s in zip(front.epsilons, front.objectives)),
            unit="m²",
            source="sec. 3 (fig. par2_pareto.png)",
            note="bounds of the single-objective problem",
        )
    )
    return out, {"front": front, "designs": designs, "workspace": ws}


EPSILON_JOINTS = ((-19 / 12, 2.0), (-17 / 12, 1.0))  # sec. 3's ε vector, q1 then q2 (× π)


def _bounds_rows() -> list[Comparison]:
    """Sec. 3 bounds (D - d, La, Lb) three times; Table 1 must satisfy the problem it solves.
    The ε vector writes each joint's range as (-low, high): q2's pair is reversed."""
    empty = [i + 1 for i, (neg, hi) in enumerate(EPSILON_JOINTS) if -neg > hi]
    out = [compare_claim(
        "the ε vector's joint bounds (-q ≤ -low, q ≤ high) are the problem's",
        "q1: -19π/12, 2π; q2: -17π/12, π",
        "q1: 19π/12 ≤ q1 ≤ 2π, as the problem's; q2: 17π/12 ≤ q2 ≤ π, empty: the problem's "
        "π ≤ q2 ≤ 17π/12 with its ends exchanged" if empty == [2] else "as the problem's",
        not empty, source="sec. 3 (ε vector)", value=float(len(empty)),
        note="the pair (-17π/12, π) must read (-π, 17π/12)" if empty else "",
    )]  # fmt: skip
    for label, box in BOUNDS.items():
        inside = ", ".join(f"{n} ∈ [{lo:.2f}, {hi:.2f}] m" for n, (lo, hi) in zip(NAMES, box))
        outside = [
            f"{n} = {v:.2f} m ∉ [{lo:.2f}, {hi:.2f}]"
            for n, v, (lo, hi) in zip(NAMES, TABLE1_DESIGN, box)
            if not lo <= v <= hi
        ]
        out.append(
            compare_claim(
                f"Table 1's design inside the bounds of the {label}",
                "implied (Table 1 solves the sec. 3 problem)",
                "; ".join(outside) or f"inside: {inside}",
                not outside,
                source="sec. 3; Table 1",
                note="sec. 3 states three different sets of bounds on (D - d, La, Lb); "
                "only the single-objective problem's contains Table 1's design",
            )
        )
    return out


def _eq6(x) -> float:
    return par2_sw_eq6(*x, "extremes")


_CRITERIA = {"numerical S_w": _area, "eq. 6 S_w ('extremes')": _eq6}


def _solve(job):
    """One ε-constraint problem ``(bounds label, criterion)``, or the front (``None``)."""
    if job is None:
        return pareto_front(
            _area, _max_kappa, BOUNDS["single-objective problem"], EPSILONS, names=NAMES,
            labels=("S_w", "max κ_J"), workers=2,
        )  # fmt: skip
    label, crit = job
    return epsilon_constraint(
        _CRITERIA[crit], _max_kappa, BOUNDS[label], KAPPA_MAX, names=NAMES,
        labels=("S_w", "max κ_J"),
    )  # fmt: skip


def figures(data: dict[str, object], X13, out_dir) -> list:
    """Workspace of Table 1's design (fig. 7), κ_J in joint space, the Pareto front."""
    from mechtol import plots

    return plots.save_all(figure_jobs(data, X13, out_dir))


def figure_jobs(data: dict[str, object], X13, out_dir) -> list:
    """The jobs of :func:`figures`, each drawing and saving one figure."""
    from mechtol import plots

    ws = data["workspace"]

    def workspace():
        ax = plots.plot_colored_points(
            ws.points[:, 0], ws.points[:, 1], ws.kappa, value_label="κ_J", highlight=X13,
            highlight_label="13 postures", equal=True,
        )  # fmt: skip
        ax.set(xlabel="x (m)", ylabel="z (m)",
               title=f"PAR2 workspace of Table 1's design: {ws.area:.4f} m² (cf. fig. 7)")
        return plots.save(ax, out_dir, "par2_workspace_kappa.png")

    def kappa_map():
        ax = plots.plot_colored_points(
            np.degrees(ws.q[:, 0]), np.degrees(ws.q[:, 1]), ws.kappa, value_label="κ_J"
        )
        ax.set(xlabel="q1 (°)", ylabel="q2 (°)", title="κ_J over the admissible joint region")
        return plots.save(ax, out_dir, "par2_kappa_map.png")

    def pareto():
        front = data["front"]
        ax = plots.plot_pareto_front(
            front.epsilons, front.objectives, reference=float(TABLE1[3]),
            reference_label="Table 1: 0.7477 m²", label="mechtol (numerical S_w)",
        )  # fmt: skip
        ax.set(xlabel="bound ε on max κ_J", ylabel="S_w (m²)", title="PAR2 Pareto front (sec. 3)")
        return plots.save(ax, out_dir, "par2_pareto.png")

    return [workspace, kappa_map, pareto]
