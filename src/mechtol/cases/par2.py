"""PAR2 case study (Brahmia et al. 2022) — partial: kinematics, sensitivity, published boxes.

Uses only mechtol's public API.  What is reproduced, corrected or still open is listed
in docs/par2.md; the workspace optimisation (Table 1) and Tables 2-3 are not reproduced yet.
"""

from __future__ import annotations

import numpy as np

from mechtol import compare_methods, numerical_jacobian, sensitivity, validate_box
from mechtol.models import (
    par2,
    par2_circle_fkm,
    par2_fkm_printed,
    par2_jy_printed,
    par2_kappa,
)
from mechtol.reproduction import CaseReport, compare_claim, info

NAME = "par2"
TITLE = "PAR2 parallel robot (Brahmia et al. 2022) — partial"
REFERENCE = "Brahmia, Kelaiaia, Chemori, Company (2022), robust design of PAR2, secs 2-4"

Y = np.array([0.275, 0.4, 0.6, 0.055] * 2)  # sec. 4: D_i, La_i, Lb_i, d_i (m)
ACCURACY = 10e-6  # m (sec. 4)
#: Table 2 (µm): the Caro-TB box with the eigenvalue modification.
TABLE2 = np.array([1.2507, 1.2606, 1.4611, 1.2535, 1.2549, 1.2426, 1.4611, 1.2563]) * 1e-6
#: Table 3 (µm): Brahmia-TB boxes, reducing Lb1, Lb2 and reducing D1, D2 (K1 = 0.7).
TABLE3_LB = (
    np.array(
        [
            1.371879358,
            1.409300567,
            1.022807173,
            1.398254927,
            1.367378340,
            1.293948264,
            1.022806135,
            1.423541509,
        ]
    )
    * 1e-6
)
TABLE3_D = (
    np.array(
        [
            0.875535965,
            1.394661933,
            1.606111709,
            1.375005988,
            0.878460239,
            1.365709043,
            1.606113004,
            1.376351467,
        ]
    )
    * 1e-6
)


def postures() -> np.ndarray:
    """13 documented postures: a 4 × 4 grid inside the joint ranges of sec. 3
    (19π/12 ≤ q1 ≤ 2π, π ≤ q2 ≤ 17π/12, 0.05 rad from the limits), keeping the assembled
    ones with κ_J ≤ 5, in order, first 13 (the postures of fig. 7 are not given numerically)."""
    g1 = np.linspace(19 * np.pi / 12 + 0.05, 2 * np.pi - 0.05, 4)
    g2 = np.linspace(np.pi + 0.05, 17 * np.pi / 12 - 0.05, 4)
    Q = np.array(np.meshgrid(g1, g2, indexing="ij")).reshape(2, -1).T
    Q = Q[np.isfinite(par2_circle_fkm(Q, Y)[:, 0])]
    return Q[par2_kappa(Q, Y) <= 5][:13]


def reproduce() -> CaseReport:
    """The PAR2 rows that mechtol can state today (see docs/par2.md for what is open)."""
    Q = postures()
    mech = par2(Q)
    X = mech.forward()
    printed = par2_fkm_printed(Q, 0.55, 0.11, 0.4, 0.6)
    J = sensitivity(mech).jacobians
    fd = numerical_jacobian(lambda y: par2_circle_fkm(Q, y), Y)  # the independent FKM
    err_closed = float(np.abs(J - fd).max() / np.abs(fd).max())
    Jy = par2_jy_printed(Q, Y)
    err_18 = float(np.abs(Jy - fd).max() / np.abs(fd).max())
    ev = np.linalg.eigvalsh(np.einsum("kin,kjn->kij", Jy, Jy))
    kappa = par2_kappa(Q, Y)
    rows = [
        compare_claim(
            "FKM, eqs 4-5 as printed",
            "z = (-β - √(β² - 4αγ))/(2α), x = a z + b",
            f"complex at {np.mean(np.isnan(printed[:, 0])):.0%} of the 13 postures",
            False,
            source="sec. 2.2",
            note="mechtol solves the loop closure (eqs 2-3); docs/par2.md, correction 1",
        ),
        compare_claim(
            "eq. 18 is the sensitivity of the FKM",
            "J_y (eq. 18)",
            f"no: {err_18:.0%} off finite differences of the FKM; the closed-loop "
            f"-(∂g/∂X)⁻¹ ∂g/∂y is within {err_closed:.0e}",
            False,
            source="sec. 4, eq. 18",
            note="eq. 17 holds the forearm angles ψ_i fixed; correction 2",
        ),
        compare_claim(
            "eigenvalues of J_yᵀJ_y (critical posture)",
            "0.5607 + 7.4393 = 8",
            f"always sum to 8 (unit columns): {ev.sum(axis=1).min():.6f} to "
            f"{ev.sum(axis=1).max():.6f}",
            bool(np.allclose(ev.sum(axis=1), 8.0)),
            source="sec. 4",
            note="the posture itself is not given",
        ),
        info(
            "κ_J (eq. 9) at the 13 postures",
            f"{kappa.min():.3f} to {kappa.max():.3f}",
            source="sec. 2.4",
        ),
    ]
    for name, box in (
        ("Table 2 box (Caro-TB, modified)", TABLE2),
        ("Table 3 box (Lb1, Lb2 reduced)", TABLE3_LB),
        ("Table 3 box (D1, D2 reduced)", TABLE3_D),
    ):
        v = validate_box(mech, box, ACCURACY)
        rows.append(
            compare_claim(
                f"{name}: error ≤ 10 µm at every posture (closed-loop model)",
                "yes",
                f"worst {v.linear.worst * 10:.3f} µm linear, "
                f"{v.worst_nonlinear * 10:.3f} µm full model, at {v.linear.worst_pose}",
                v.passed,
                unit="µm",
                source="secs 4, 4.1",
                note=""
                if v.passed
                else "the published box has rejects under the physical "
                "model at mechtol's 13 postures (docs/par2.md)",
            )
        )
    comparison = compare_methods(
        mech,
        ACCURACY,
        minimum=0.5e-6,
        methods=("exact", "caro-modified", "brahmia", "sufficient"),
        options={"brahmia": {"reduce": ["Lb1", "Lb2"]}},
    )
    exact = comparison[0].box
    rows.append(
        info(
            "exact box at the 13 postures (µm)",
            ", ".join(f"{v * 1e6:.4f}" for v in exact.tolerances),
            unit="µm",
            note=f"{exact.status}, gap {exact.duality_gap:.1e}; volume ×"
            f"{exact.volume / np.prod(2 * TABLE2):.3g} of Table 2's",
        )
    )
    return CaseReport(
        NAME, TITLE, REFERENCE, tuple(rows), {"mech": mech, "X": X, "comparison": comparison}
    )


def figures(report: CaseReport, out_dir) -> list:
    """Workspace coloured by κ_J (cf. fig. 7), error per sample of the exact box (cf. fig. 11)."""
    import matplotlib.pyplot as plt

    from mechtol import plots

    g1 = np.linspace(19 * np.pi / 12, 2 * np.pi, 160)
    g2 = np.linspace(np.pi, 17 * np.pi / 12, 160)
    Q = np.array(np.meshgrid(g1, g2, indexing="ij")).reshape(2, -1).T
    C = par2_circle_fkm(Q, Y)
    ok = np.isfinite(C[:, 0])
    k = par2_kappa(Q[ok], Y)
    fig, ax = plt.subplots(figsize=(6, 4.5), layout="constrained")
    sc = ax.scatter(C[ok, 0], C[ok, 1], c=np.minimum(k, 10), s=2, cmap="viridis")
    X = report.data["X"]
    ax.plot(X[:, 0], X[:, 1], "r*", ms=9, label="13 postures")
    fig.colorbar(sc, label="κ_J (clipped at 10)")
    ax.set(
        xlabel="x (m)",
        ylabel="z (m)",
        aspect="equal",
        title="PAR2 workspace (sec. 3 joint ranges), κ_J (cf. fig. 7)",
    )
    ax.legend(fontsize=8)
    paths = [plots.save(ax, out_dir, "par2_workspace_kappa.png")]
    exact = report.data["comparison"][0].box
    paths.append(
        plots.error_per_sample_figure(
            report.data["mech"],
            exact.tolerances,
            ACCURACY,
            out_dir,
            "par2_error_per_sample.png",
            title="PAR2: exact box, uniform samples (cf. fig. 11)",
        )
    )
    return paths
