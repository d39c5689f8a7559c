"""Quantities with units at the edges: ``"10 um"`` → 1e-5 (SI inside mechtol).

Lengths: m, mm, um (µm, micron), nm, in, mil.  Angles: rad, mrad, urad (µrad), deg,
arcmin, arcsec.  A bare number is taken in the SI unit of its kind (m or rad).
"""

from __future__ import annotations

import math
import re

from .errors import InputError

__all__ = ["ANGLE_UNITS", "LENGTH_UNITS", "format_percent", "format_plain", "format_quantity",
           "parse_quantity", "parse_with_unit"]

LENGTH_UNITS = {"m": 1.0, "mm": 1e-3, "um": 1e-6, "µm": 1e-6, "micron": 1e-6, "nm": 1e-9,
                "in": 0.0254, "mil": 2.54e-5}  # fmt: skip
ANGLE_UNITS = {"rad": 1.0, "mrad": 1e-3, "urad": 1e-6, "µrad": 1e-6, "deg": math.pi / 180,
               "arcmin": math.pi / 10800, "arcsec": math.pi / 648000}  # fmt: skip
_KINDS = {"length": LENGTH_UNITS, "angle": ANGLE_UNITS}
_RE = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([^\s\d].*?)?\s*$")


def parse_quantity(value: str | float | int, kind: str = "length") -> float:
    """The SI value of ``value`` (``"10 um"``, ``"0.5 deg"``, or a bare number in SI).

    Raises
    ------
    InputError
        For text that is not ``number [unit]``, a unit of another kind, or an unknown unit
        (the message lists the known ones).
    """
    units = _KINDS[kind]
    if isinstance(value, bool):
        raise InputError(f"{value!r} is not a {kind}")
    if isinstance(value, int | float):
        if not math.isfinite(value):
            raise InputError(f"{value!r} is not a finite {kind}")
        return float(value)
    if not isinstance(value, str):
        raise InputError(f"{value!r} is not a {kind} (give a number or text like '10 um')")
    m = _RE.match(value)
    if not m:
        raise InputError(f"{value!r} is not a {kind}: write a number and a unit, e.g. '10 um'")
    number, unit = float(m.group(1)), (m.group(2) or "").strip()
    if not math.isfinite(number):
        raise InputError(f"{value!r} is not a finite {kind}")
    if not unit:
        return number
    if unit not in units:
        other = next((k for k, u in _KINDS.items() if unit in u), None)
        hint = f" ({unit!r} is {'an' if other == 'angle' else 'a'} {other} unit)" if other else ""
        raise InputError(f"unknown {kind} unit {unit!r} in {value!r}{hint}; use {', '.join(units)}")
    return number * units[unit]


EXAMPLES = {"length": "'50 um'", "angle": "'20 arcsec'"}


LARGEST = 1e3  # m or rad: a tolerance or bound beyond it is a typo, and overflows downstream


def parse_with_unit(value: str | float | int, kind: str = "length") -> float:
    """:func:`parse_quantity` for what a user writes in a file: the unit is required (a bare
    number or a string without a unit is refused, its unit would be a guess), except for 0;
    magnitudes above :data:`LARGEST` (1 km, 1000 rad) are refused.

    >>> parse_with_unit("10 um"), parse_with_unit("0"), parse_with_unit(0)
    (1e-05, 0.0, 0.0)
    >>> parse_with_unit("50")
    Traceback (most recent call last):
    ...
    mechtol.errors.InputError: '50' has no unit; write the length with its unit, e.g. '50 um'
    """
    si = parse_quantity(value, kind)
    unitless = not isinstance(value, str) or not (_RE.match(value).group(2) or "").strip()
    if unitless and si != 0:
        shown = repr(value) if isinstance(value, str) else _as_written(value)
        raise InputError(f"{shown} has no unit; write the {kind} with its unit, e.g. "
                         f"{EXAMPLES[kind]}")  # fmt: skip
    if abs(si) > LARGEST:
        raise InputError(f"{value!r} is beyond {LARGEST:g} {'m' if kind == 'length' else 'rad'}; "
                         f"no mechanism's {kind} tolerance or bound is that large")  # fmt: skip
    return si


def format_quantity(value: float, unit: str, digits: int = 4) -> str:
    """``value`` (SI) in ``unit``, e.g. ``format_quantity(1e-5, "um") == "10 um"``."""
    scale = LENGTH_UNITS.get(unit) or ANGLE_UNITS.get(unit)
    if scale is None:
        raise InputError(f"unknown unit {unit!r}")
    return f"{value / scale:.{digits}g} {unit}"


def format_percent(value: float, digits: int = 1) -> str:
    """A percentage with ``digits`` decimals, never ``-0.0`` (a rounding residue is zero).

    >>> format_percent(-1e-9), format_percent(33.349, 2)
    ('0.0', '33.35')
    """
    text = f"{value:.{digits}f}"
    return f"{0.0:.{digits}f}" if float(text) == 0 else text


def format_plain(value: float, digits: int = 4) -> str:
    """``value`` with ``digits`` significant digits, never in exponent form (a message in
    the study's units reads ``100000 nm``, not ``1e+05 nm``); never ``-0``.

    >>> format_plain(1e5), format_plain(2e-6), format_plain(48481.37)
    ('100000', '0.000002', '48480')
    """
    import numpy as np

    text = np.format_float_positional(float(value) + 0.0, precision=digits, unique=False,
                                      fractional=False, trim="-")  # fmt: skip
    return text


def _as_written(value: float) -> str:
    """A number as a user writes it: shortest digits, no exponent (``0.000005``, ``50``)."""
    import numpy as np

    return np.format_float_positional(float(value), unique=True, trim="-")
