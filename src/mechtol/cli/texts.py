"""Texts the tables, the report and the table files share: rates, Monte Carlo results,
worst errors and comparison rows as a user reads them."""

from __future__ import annotations

__all__ = ["comparison_cells", "linear_text", "rate_text", "reject_text", "volume_ratios"]


def rate_text(rate: float) -> str:
    """A reject rate as a shop reads it: ppm below 1 %, else percent."""
    if rate >= 1e-2:
        return f"{rate:.3%}"
    ppm = rate * 1e6
    return f"{ppm:,.0f} ppm" if ppm >= 100 else f"{ppm:.3g} ppm"


def reject_text(mc) -> str:
    """A Monte Carlo reject rate with its 95 % interval, in ppm when small (an upper bound
    when no reject was seen: never "[0.00%, 0.00%]")."""
    lo, hi = mc.reject_interval
    rejects = round(mc.reject_rate * mc.samples)
    if rejects == 0:
        bound = f"{hi * 1e6:.3g} ppm" if hi < 1e-3 else f"{hi:.3%}"
        return f"0 of {mc.samples} (95 % upper bound {bound})"
    if hi < 1e-3:
        return f"{mc.reject_rate * 1e6:.3g} ppm [{lo * 1e6:.3g}, {hi * 1e6:.3g}] ppm"
    return f"{mc.reject_rate:.4%} [{lo:.3%}, {hi:.3%}]"


def comparison_cells(row) -> tuple[str, str, str, str]:
    """Worst linear / C, worst full model / C, rejects and note of a compared method's
    :class:`~mechtol.study.workflow.ComparisonRow`; a failed method says so, with its reason
    in full."""
    if row.failed:
        return "—", "—", "—", f"failed: {row.note}"
    return (f"{row.worst_linear:.4f}", f"{row.worst_nonlinear:.4f}",
            "yes" if row.rejects else "no", row.note)  # fmt: skip


def volume_ratios(rows) -> tuple[list[str], str | None]:
    """Each row's issued volume relative to the first row that has one ("—" for a failed
    row), and that row's method (None when every method failed)."""
    ref = next((r for r in rows if r.volume), None)
    if ref is None:
        return ["—"] * len(rows), None
    return ["—" if r.volume is None else f"{r.volume / ref.volume:.4g}" for r in rows], ref.method


def linear_text(st, v) -> str:
    """The linear worst error and where: one pose, or each requirement's own."""
    lin = v.linear
    if st.blocks:
        return f"{st.error_text(lin.worst, lin.block_errors, lin.poses)} (linear)"
    return f"{st.error_text(lin.worst)} (linear, binding at {lin.worst_pose})"

