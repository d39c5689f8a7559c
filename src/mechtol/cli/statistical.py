"""The statistical tables of ``synthesize`` and ``validate`` (``[synthesis.statistical]``):
the statistical table beside the worst-case one, and the reject rate of a given table."""

from __future__ import annotations

import numpy as np
from rich.table import Table

from .safety import escape_rich as _e
from .texts import rate_text

__all__ = ["rate_text", "robots_verdict", "simulated_pose_text", "statistical_tables"]


def _mc_text(mc) -> str:
    if mc is None:
        return ""
    i = int(np.argmax(mc.rates))
    lo, hi = mc.intervals[i]
    return (f"; full-model Monte Carlo ({mc.samples:,} samples at each of {len(mc.poses)} worst "
            f"poses): {rate_text(mc.rates[i])} at {mc.poses[i]}, 95 % interval "
            f"[{rate_text(lo)}, {rate_text(hi)}]")  # fmt: skip


def _robots_text(robots, study=None) -> str:
    """The share of robots that fail at one pose or more, as the Monte Carlo found it."""
    from ..study.statistical import task_text

    if robots is None:
        return ""
    return (f"; {robots.text()} fail at one of {task_text(study, robots.poses)} or more (95 %, "
            f"{robots.how}, linear model; certified between "
            f"{rate_text(robots.lower)} and {rate_text(robots.upper)})")  # fmt: skip


def _blocks_text(r) -> str:
    """Each requirement's own certified rate (position and orientation apart)."""
    if r.blocks < 2 or r.block_rates is None:
        return ""
    parts = [f"{name} ≤ {rate_text(r.block_rates[:, b].max())} at "
             f"{r.poses[int(np.argmax(r.block_rates[:, b]))]}"
             for b, name in enumerate(r.block_labels)]  # fmt: skip
    return f" ({', '.join(parts)}; their sum bounds the pose's rate)"


def _title(settings, dist) -> str:
    target = "" if settings.reject_rate is None else f"target {rate_text(settings.reject_rate)}, "
    return f"{target}{dist.describe()}"


def statistical_tables(result) -> list[Table]:
    """The tables of a synthesis's or validation's ``statistical`` part (none without it)."""
    stat = getattr(result, "statistical", None)
    if stat is None:
        return []
    if hasattr(stat, "table"):
        return [_synthesis_table(result, stat)]
    return [_validation_table(result, stat)]


def _synthesis_table(result, stat) -> Table:
    st, t = result.study, stat.table
    t_ = Table(title=f"{_e(st.name)}: statistical table ({t.method}, {t.status}; "
                     f"{_title(stat.settings, t.distribution)}) beside the worst-case one")
    for col in ("parameter", "worst case (issued)", "statistical", "gain",
                "variance share % (worst pose)"):  # fmt: skip
        t_.add_column(col, justify="left" if col == "parameter" else "right")
    share = variance_shares(stat.problem, t)
    for i, n in enumerate(st.variables):
        t_.add_row(_e(n), _e(result.issued.texts[i]), _e(result.statistical_texts[i]),
                   f"{stat.gains[i]:.3g}×", f"{share[i]:.1f}")  # fmt: skip
    r = t.rate
    gap = "" if t.optimality_gap is None else f", optimality gap ≤ {t.optimality_gap:.1%}"
    if getattr(stat, "found", None) is not None and t.optimality_gap is not None:
        gap += " (against the per-pose optimum at the target, which bounds every table "
        gap += "meeting it per robot)"
    grown = getattr(stat, "grown", None)
    if grown is not None and grown.steps:
        gap += (f"; rounded down, then {len(grown.steps)} steps up within the target "
                f"({rate_text(grown.before / grown.robots)} → "
                f"{rate_text(grown.rejects / grown.robots)} "
                f"{'of robots' if stat.settings.per == 'robot' else 'at the worst pose'}, "
                "the same robots)")
    pose = (f"reject rate ≤ {rate_text(r.worst_rate)} at the worst pose "
            f"({_e(r.worst_pose)}){_e(_blocks_text(r))} (certified, linear model, each pose "
            f"alone){simulated_pose_text(stat.robots, r)}")  # fmt: skip
    if stat.settings.per == "robot" and stat.robots is not None and t.method == "target":
        verdict = robots_verdict(stat.robots, stat.settings, stat.study)
        lead = f"the printed table: {verdict}; {pose}"
    else:
        lead = f"the printed table: {pose}{_robots_text(stat.robots, stat.study)}"
    full = getattr(stat, "robots_full", None)
    full = "" if full is None else (f"; full model: {full.text()} ({full.robots:,} robots, "
                                    "95 %)")  # fmt: skip
    full += _region_text(stat)
    t_.caption = (f"{lead}{full}; gain {stat.gain:.3g}× (geometric mean){gap}"
                  f"{_mc_text(stat.monte_carlo)}")  # fmt: skip
    return t_


def variance_shares(problem, table) -> np.ndarray:
    """Each error's share (%) of the normalised error's variance at the table's worst pose:
    ``Σ_i M_ij² v_j / Σ_ij M_ij² v_j`` (the statistical counterpart of the worst case's
    contribution; a calibrated robot's noise counts in the total)."""
    k = int(np.argmax(table.rate.rates))
    d = np.asarray(table.rate.tolerances, float)
    v = table.distribution.variance(d, list(problem.names))
    part = (problem.normalized[k] ** 2).sum(axis=0) * v
    return 100.0 * part / part.sum() if part.sum() > 0 else np.zeros_like(part)


def simulated_pose_text(robots, rate) -> str:
    """For bounded errors, whose certified per-pose rate is an upper bound only: the worst
    pose's simulated rate (the robots' own counts at each pose, exact upper bound)."""
    up = None if robots is None else robots.pose_upper()
    if up is None or rate.distribution.kind == "normal":
        return ""
    return (f"; simulated: ≤ {rate_text(up)} at the worst pose (95 %, {robots.robots:,} "
            "robots, linear model)")


def _region_text(stat) -> str:
    """The share of robots over a dense draw of the study's region, when it has one."""
    dense = getattr(stat, "robots_region", None)
    if dense is None:
        return ""
    return (f"; at these and {dense.poses - len(stat.problem.poses):,} more postures drawn "
            f"from the region: {dense.text()} fail at one or more (95 %, {dense.how}, linear "
            "model)")


def robots_verdict(robots, settings, study=None) -> str:
    """``728 ppm of robots [676, 783] fail … ≤ target 1,000 ppm? yes (…)``: the share of
    robots against a per-robot target."""
    from ..study.statistical import task_text

    ok = "yes" if robots.estimate <= settings.reject_rate else "NO"
    return (f"{robots.text()} fail at one of {task_text(study, robots.poses)} or more ≤ target "
            f"{rate_text(settings.reject_rate)} of robots? {ok} (95 %, {robots.how}, "
            f"linear model; certified between {rate_text(robots.lower)} and "
            f"{rate_text(robots.upper)})")  # fmt: skip



def _validation_table(result, stat) -> Table:
    st, r = result.study, stat.rate
    what = _title(stat.settings, r.distribution)
    t = Table(title=f"{_e(st.name)}: reject rate of the table ({what})")
    t.add_column("pose")
    t.add_column("reject rate ≤ (certified)", justify="right")
    t.add_column("≥", justify="right")
    t.add_column("Cpk-like", justify="right")
    for i in np.argsort(-r.rates)[:5]:
        cpk = f"{r.cpk[i]:.3g}" if np.isfinite(r.cpk[i]) else "∞ (no reject)"
        t.add_row(_e(r.poses[i]), rate_text(r.rates[i]), rate_text(r.lower[i]), cpk)
    if stat.settings.per == "robot" and stat.robots is not None and stat.passed is not None:
        verdict = robots_verdict(stat.robots, stat.settings, stat.study)
    else:
        verdict = {None: "no target given", True: "within the target at each pose alone",
                   False: "ABOVE the target at the worst pose"}[stat.passed]  # fmt: skip
        verdict += simulated_pose_text(stat.robots, r) + _robots_text(stat.robots, stat.study)
    verdict += _region_text(stat)
    t.caption = (f"the 5 worst poses{_e(_blocks_text(r))}; {verdict}"
                 f"{_mc_text(stat.monte_carlo)}")  # fmt: skip
    return t
