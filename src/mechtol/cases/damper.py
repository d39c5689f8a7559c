"""Damper case study (Caro, Bennis & Wenger 2005, sec. 3, figs 4-7).

RI1 (condition number) and RI2 (largest singular value) of the sensitivity
Jacobian of ``f = [X0, φ]`` to relative variations of ``p = [F0, ω]``, as the
mass M varies and ``Cd`` keeps ``X0 = 0.1 m``.  Uses only mechtol's public API.
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy.optimize import minimize_scalar

from mechtol import robust_dimensions, robustness_indices, sensitivity
from mechtol.models import damper, damper_max_mass
from mechtol.reproduction import CaseReport, below, compare_claim, compare_number, explained, info

from .catalog import case_info

NAME, TITLE, REFERENCE, COST = case_info("damper")

#: Published values, as printed (sec. 3).
PAPER = {
    "M_max": "2.533",  # kg, sec. 3 text under fig. 6
    "alpha_ri1_min": "0.54",  # M/M_max minimising RI1, fig. 5
    "Cd_half": "13.78",  # N s/m at M/M_max = 1/2 (Chen/Parkinson algorithm)
    "alpha_chen": "0.5",  # M/M_max found by that algorithm (printed 1/2)
}
#: Masses (as M/M_max) of the ellipses drawn like fig. 7.
ELLIPSE_RATIOS = (0.2, 0.4, float(np.sqrt(2 / 7)), 0.7071, 0.9)
_BOX = 0.1  # ΔF0/F0 = Δω/ω = 0.1 (sec. 3, Chen/Parkinson)


def paper_jacobian(alpha: float) -> np.ndarray:
    """The sensitivity Jacobian as printed in sec. 3 (``α = X0 ω² M / F0``)."""
    return np.array([[1.0, -1.0 - alpha**2], [0.0, alpha * np.sqrt(1.0 - alpha**2)]])


def jacobian_at(alpha: float) -> np.ndarray:
    """J_p derived by mechtol from the model (complex step, relative variations)."""
    mech = damper(alpha * damper_max_mass())
    return sensitivity(mech, wrt="parameters", jacobian="complex").jacobians[0]


def _worst_corner(alpha: float) -> float:
    """Worst linearised ‖δf‖ over the corners of the ±10 % box of (F0, ω)."""
    J = jacobian_at(alpha)
    corners = np.array(list(itertools.product((-_BOX, _BOX), repeat=2)))
    return float(np.max(np.linalg.norm(corners @ J.T, axis=1)))


def _argmin_alpha(size) -> float:
    """M/M_max minimising a size measure of the ellipse, from its singular values."""
    res = minimize_scalar(
        lambda a: size(np.linalg.svd(jacobian_at(a), compute_uv=False)),
        bounds=(1e-3, 1 - 1e-3),
        method="bounded",
        options={"xatol": 1e-10},
    )
    return float(res.x)


def reproduce() -> CaseReport:
    """Run the damper study and compare every published number."""
    m_max = damper_max_mass()
    alphas = np.linspace(0.005, 0.995, 199)
    J = np.stack([jacobian_at(a) for a in alphas])
    ri1, ri2 = robustness_indices(J)
    jerr = max(np.abs(J[i] - paper_jacobian(a)).max() for i, a in enumerate(alphas))

    def index(which: int):
        return lambda x: float(robustness_indices(jacobian_at(x[0] / m_max))[which])

    opt1 = robust_dimensions(
        index(0), [(0.01 * m_max, 0.99 * m_max)], names=("M",), criterion="RI1", starts=6, rng=0
    )
    opt2 = robust_dimensions(
        index(1), [(0.01 * m_max, 0.99 * m_max)], names=("M",), starts=6, rng=0
    )
    chen = robust_dimensions(
        lambda x: _worst_corner(x[0] / m_max),
        [(0.5 * m_max, 0.999 * m_max)],
        names=("M",),
        criterion="worst-case ||δf||",
        starts=6,
        rng=0,
    )
    a_chen = chen.x[0] / m_max
    cd_chen = damper(chen.x[0]).variables[1].nominal
    a1 = opt1.x[0] / m_max
    increasing = bool(np.all(np.diff(ri2) > 0))

    s = np.linalg.svd(J, compute_uv=False)
    minor = 1.0 / s[:, 0]
    a_area = _argmin_alpha(lambda sv: 1.0 / (sv[0] * sv[1]))
    a_major = _argmin_alpha(lambda sv: 1.0 / sv[1])
    a_minor = _argmin_alpha(lambda sv: 1.0 / sv[0])
    minor_decreasing = bool(np.all(np.diff(minor) < 0))
    # the paper's claim holds if one size measure is smallest at the RI1 minimiser
    smallest_at_ri1 = any(abs(a - a1) < 1e-3 for a in (a_area, a_major, a_minor))
    rows = (
        compare_number("M_max", PAPER["M_max"], m_max, unit="kg", source="sec. 3"),
        compare_claim(
            "J_p from the model vs the printed matrix",
            "J = [[1, -1-α²], [0, α√(1-α²)]]",
            f"max |ΔJ| {below(jerr)} over {alphas.size} masses",
            jerr < 1e-9,
            source="sec. 3, eq. 6",
            note="complex-step derivative of X0, φ with relative variations of F0, ω",
        ),
        compare_number(
            "M/M_max minimising RI1",
            PAPER["alpha_ri1_min"],
            a1,
            source="sec. 3, fig. 5",
            why_differs=f"exact minimiser is √(2/7) = {np.sqrt(2 / 7):.4f} (RI1 = 3+√10); "
            "the printed 0.54 is 0.006 off (likely read off fig. 5)",
        ),
        compare_claim(
            "RI2 against M",
            "increasing (fig. 6)",
            f"{'strictly increasing' if increasing else 'not monotonic'}, "
            f"{ri2[0]:.4f} to {ri2[-1]:.4f}; minimiser at the lower bound M/M_max = "
            f"{opt2.x[0] / m_max:.3f}",
            increasing,
            source="sec. 3, fig. 6",
            note="limits √2 (M→0) and √5 (M→M_max)",
        ),
        explained(
            compare_number(
                "M/M_max, worst-case ±10 % algorithm",
                PAPER["alpha_chen"],
                a_chen,
                source="sec. 3 (Chen [4], Parkinson [19])",
            ),
            assumption="the algorithm minimises the linearised worst corner over M/M_max ≥ "
            "1/2 (the paper does not state its objective)",
            possible=True,
            why="the worst corner increases with M, so the bound M/M_max = 1/2 is active: "
            "the value is the bound, not a finding of the model",
        ),
        compare_number(
            "C_d at M/M_max = 1/2", PAPER["Cd_half"], cd_chen, unit="N·s/m", source="sec. 3"
        ),
        compare_claim(
            "fig. 7: ellipse at the RI1 minimiser is the smallest",
            "smallest at M/M_max = 0.54",
            f"smallest area at M/M_max = {a_area:.4f}; smallest minor semi-axis at "
            f"{a_minor:.3f} (the upper end); smallest major semi-axis at {a_major:.3f}",
            smallest_at_ri1,
            source="sec. 3, fig. 7",
            note=""
            if smallest_at_ri1
            else f"at the RI1 minimiser {a1:.4f} the ellipse is smallest by none of area, minor or "
            "major semi-axis",
        ),
        explained(
            compare_claim(
                "fig. 7: the smaller M, the larger the ellipse",
                "yes",
                f"minor semi-axis (1/RI2) "
                f"{'decreases' if minor_decreasing else 'does not decrease'} with M; "
                f"the area decreases only below M/M_max = {a_area:.4f}",
                minor_decreasing,
                source="sec. 3, fig. 7",
            ),
            assumption="the size of an ellipse read as its minor semi-axis",
            possible=True,
            why=f"by area the claim fails above M/M_max = {a_area:.4f}",
            why_differs="the minor semi-axis does not decrease with M either",
        ),
        info(
            "RI1 at its minimum",
            f"{ri1.min():.4f} (grid), exact 3+√10 = {3 + np.sqrt(10):.4f}",
            source="fig. 5",
            value=float(opt1.index),
        ),
    )
    data = {
        "alphas": alphas,
        "ri1": ri1,
        "ri2": ri2,
        "m_max": m_max,
        "ellipses": {a: jacobian_at(a) for a in ELLIPSE_RATIOS},
    }
    return CaseReport(NAME, TITLE, REFERENCE, rows, data)


def figures(report: CaseReport, out_dir) -> list:
    """Figs 5, 6 and 7 of the paper, written as PNG files into ``out_dir``."""
    from mechtol import plots

    d = report.data

    def ri(key: str, fig: str):
        return lambda: plots.save(
            plots.plot_index_curve(
                d["alphas"], d[key], "M/M_max", key.upper(),
                title=f"Damper: {key.upper()} (fig. {fig})",
            ),
            out_dir,
            f"damper_{key}.png",
        )  # fmt: skip

    def ellipses():
        return plots.save(
            plots.plot_ellipses(
                {f"M/M_max={a:.3g}": J for a, J in d["ellipses"].items()},
                bound=1.0,
                labels=("δF0/F0", "δω/ω"),
                title="Damper: sensitivity ellipses, ‖δf‖ = 1 (fig. 7)",
            ),
            out_dir,
            "damper_ellipses.png",
        )

    return plots.save_all([ri("ri1", "5"), ri("ri2", "6"), ellipses])
