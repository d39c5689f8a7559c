"""The issued tolerance table as the CLI prints it (``synthesize``, ``synthesize --certify``)."""

from __future__ import annotations

import numpy as np
from rich.table import Table

from ..units import format_percent
from .safety import escape_rich as _e

__all__ = ["tolerance_table"]


def tolerance_table(st, issued, title: str, noise_share: float | None = None) -> Table:
    """An issued table as printed: parameter, nominal, ± tolerance, grade (when any) and
    contribution, largest first; a calibrated study's measurement noise last (its share:
    ``noise_share``, or the noise columns' contributions)."""
    t = Table(title=title)
    grades = any(g is not None for g in issued.grades)
    for col in ("parameter", "nominal", "± tolerance", "grade", "contribution %"):
        if col != "grade" or grades:
            t.add_column(col, justify="left" if col in ("parameter", "grade") else "right")
    l = len(st.variables)  # after calibration, the measurement noise's columns follow
    contrib = issued.contributions  # of the printed table, at its worst pose and corner
    if contrib is None:
        contrib = np.full(len(issued.tolerances), np.nan)
    for i in _by_contribution(contrib[:l]):
        grade = [issued.grades[i] or "—"] if grades else []
        t.add_row(_e(st.variables[i]), st.nominal_text(st.variables[i]), _e(issued.texts[i]),
                  *grade, format_percent(contrib[i]))  # fmt: skip
    if st.calibration is not None:
        c = st.spec.calibration
        noise = (f"± {_e(c.noise)}" if c.noise else f"σ = {_e(c.noise_sigma)}") + (
            f", {_e(c.noise_angle)}" if c.noise_angle else "") + " per coordinate"
        share = float(np.sum(contrib[l:])) if noise_share is None else noise_share
        t.add_row("measurement noise", "—", noise, *(["—"] if grades else []),
                  format_percent(share))  # fmt: skip
    return t


def _by_contribution(contrib) -> list[int]:
    """Row order: largest contribution first (the table's order when there is none)."""
    c = np.nan_to_num(np.asarray(contrib, float), nan=-np.inf)
    return [int(i) for i in np.argsort(-c, kind="stable")]
