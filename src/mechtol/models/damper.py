"""Mass-damper driven by ``F(t) = F0 cos(ωt)`` (Caro et al. 2005, sec. 3, fig. 4).

Steady state: ``X0 = F0 / (ω sqrt(Cd² + ω² M²))`` and ``φ = atan(ω M / Cd)``.
Design variables ``x = [M, Cd]``; design parameters ``p = [F0, ω]`` with
relative variations; performances ``f = [X0, φ]`` with ``δX0/X0`` relative and
``δφ`` absolute.  Holding ``X0`` at its nominal value ties ``Cd`` to ``M``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .._validation import positive_scalar
from ..errors import InputError
from ..model import Output, Poses, Variable

__all__ = ["Damper", "damper", "damper_max_mass"]


def damper_max_mass(F0: float = 10.0, omega: float = 2 * np.pi, X0: float = 0.1) -> float:
    """Largest mass for which ``X0`` can be reached (``Cd = 0``): ``F0 / (ω² X0)``."""
    return positive_scalar(F0, "F0") / (
        positive_scalar(omega, "omega") ** 2 * positive_scalar(X0, "X0")
    )


@dataclass(frozen=True)
class Damper:
    """The damper as a :class:`~mechtol.Mechanism` (one operating point)."""

    variables: tuple[Variable, ...]
    parameters: tuple[Variable, ...]
    name: str = "damper"

    @property
    def outputs(self) -> tuple[Output, ...]:
        """Amplitude (relative variation) and phase (absolute)."""
        return (Output("X0", "m", "relative"), Output("phi", "rad", "absolute"))

    @property
    def poses(self) -> Poses:
        """A single operating point."""
        return Poses.single("steady state")

    def performance(self, x: NDArray, p: NDArray, poses: NDArray) -> NDArray:
        """``[X0, φ]``; accepts complex input (complex-step Jacobians)."""
        M, Cd = x[0], x[1]
        F0, w = p[0], p[1]
        X0 = F0 / (w * np.sqrt(Cd**2 + w**2 * M**2))
        phi = np.arctan(w * M / Cd)
        return np.array([[X0, phi]])


def damper(mass: float, *, F0: float = 10.0, omega: float = 2 * np.pi, X0: float = 0.1) -> Damper:
    """The damper of mass ``mass`` whose ``Cd`` keeps the amplitude at ``X0``.

    Parameters
    ----------
    mass : float
        Mass M (kg), ``0 < M < M_max``.
    F0, omega, X0 : float
        Force amplitude (N), pulsation (rad/s), amplitude to keep (m).
        Defaults are the paper's: 10 N, 2π rad/s, 0.1 m.

    Raises
    ------
    InputError
        If ``mass`` is not in ``(0, M_max)``.
    """
    M = positive_scalar(mass, "mass M")
    m_max = damper_max_mass(F0, omega, X0)
    if M >= m_max:
        raise InputError(
            f"mass M = {M:g} kg is not below M_max = {m_max:.6g} kg: no damping coefficient "
            f"keeps the amplitude at X0 = {X0:g} m"
        )
    Cd = np.sqrt((F0 / (omega * X0)) ** 2 - (omega * M) ** 2)
    return Damper(
        variables=(
            Variable("M", M, "kg", (0.0, m_max)),
            Variable("Cd", float(Cd), "N*s/m", (0.0, np.inf)),
        ),
        parameters=(
            Variable("F0", F0, "N", variation="relative"),
            Variable("omega", omega, "rad/s", variation="relative"),
        ),
    )
