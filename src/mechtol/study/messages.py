"""Library errors said in a study's terms: its keys, its units (µm, arcsec), its names."""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from contextlib import contextmanager

from ..errors import SolverError
from ..tolerancing.box import InfeasibleRateError, InfeasibleToleranceError
from ..units import ANGLE_UNITS, LENGTH_UNITS, format_plain
from .spec import SpecError, locate

__all__ = ["budget_message", "display_units", "study_terms"]

# a unit of display: (text, SI per unit)
Unit = tuple[str, float]


def display_units(study) -> dict[str, Unit]:
    """Each varying parameter's report unit, and ``"position"`` / ``"orientation"`` for the
    errors (the study's error unit; the report's angle unit)."""
    out = {n: (study.unit_of(n), (ANGLE_UNITS if study.is_angle(n) else LENGTH_UNITS)[
        study.unit_of(n)]) for n in study.variables}  # fmt: skip
    out["position"] = study.error_unit
    out["orientation"] = (study.angle_unit, ANGLE_UNITS[study.angle_unit])
    cal = getattr(study, "calibration", None)
    if cal is not None:  # the instrument's noise columns of a calibrated robot's problem
        length = (study.length_unit, LENGTH_UNITS[study.length_unit])
        for i in range(len(cal.poses)):
            for a in cal.coordinates:
                out[f"noise M{i + 1}.{a}"] = length if a in "xyz" else out["orientation"]
    return out


def _q(value: float, unit: Unit, up: bool = False) -> str:
    """``value`` (SI) in ``unit``, 4 significant digits (rounded up with ``up``: a bound the
    minima allow must hold as printed)."""
    v = value / unit[1]
    if up and v > 0:
        q = 10.0 ** (math.floor(math.log10(v)) - 3)
        v = math.ceil(v / q * (1 - 1e-12)) * q
    return f"{format_plain(v)} {'µm' if unit[0] == 'um' else unit[0]}"


def budget_message(exc: InfeasibleToleranceError, units: Mapping[str, Unit], where: str) -> str:
    """``where: tolerances.minimum: …`` — the error the minima give alone at the limiting
    pose against C, the parameters that use it up (minimum × lever = error alone) and the C
    they allow, in the study's units."""
    err = units["orientation" if exc.which == "orientation" else "position"]
    parts = []
    for name, t, alone in exc.shares[:4]:
        u = units.get(name, ("", 1.0))
        lever = ""  # an angle moves the tool point by its lever arm (m per rad)
        if err[0] == "µm" and u[0] in ANGLE_UNITS and t > 0:
            lever = f" on a {format_plain(alone / t, 3)} m lever"
        parts.append(f"{name} {_q(t, u)}{lever} gives {_q(alone, err)} alone")
    more = len(exc.shares) - len(parts)
    which = f"{exc.which} " if exc.which else ""
    lowered = "" if exc.requirement is None else (
        f" (the certification lowered the synthesis bound from C = {_q(exc.requirement, err)} "
        f"after {exc.rounds} round(s): its margin for the error between the poses and of the "
        "full model over the region)")  # fmt: skip
    at = "over all poses (Σ_j Δ_j max_k ‖J_k e_j‖, the sufficient method's condition)" if (
        exc.pose == "all poses") else f"at pose {exc.pose}"  # fmt: skip
    return (f"{where}: tolerances.minimum: the minimum (and fixed) tolerances alone give "
            f"{_q(exc.smallest_bound, err)} {at}, above the {which}bound "
            f"{_q(exc.bound, err)}{lowered}" + (": " if parts else "") + "; ".join(parts)
            + (f"; and {more} more" if more > 0 else "")
            + f"; these minima allow a bound of {_q(exc.smallest_bound, err, up=True)} or "
            "more")  # fmt: skip


@contextmanager
def study_terms(study) -> Iterator[None]:
    """Infeasible minima said in the study's terms (:func:`.messages.budget_message`)."""
    where = locate(study.spec_text, study.path, "tolerances", "minimum")
    try:
        yield
    except InfeasibleToleranceError as exc:
        raise SpecError(budget_message(exc, display_units(study), where)) from None
    except InfeasibleRateError as exc:
        raise SpecError(f"{where}: tolerances.minimum: {exc}") from None
    except SolverError as exc:
        key = "cost" if study.cost is not None else "method"
        raise SpecError(f"{locate(study.spec_text, study.path, 'synthesis', key)}: the convex "
                        f"solver ended with status {exc.status!r} (a badly scaled or infeasible "
                        "program): try fewer poses or tolerances, a tolerances.maximum on the "
                        "parameters of negligible effect, minima and maxima of one order of "
                        "magnitude, a milder synthesis.cost, or synthesis.method = "
                        "\"sufficient\"") from None
