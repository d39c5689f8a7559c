"""The mechanism model: what a mechanism is for mechtol (Caro et al. 2005, eqs 1-2).

A mechanism has named design variables ``x`` (dimensions the designer chooses),
named design parameters ``p`` (quantities outside the designer's control), a set
of poses at which it is used, and a performance function ``f(x, p, poses)``
returning one performance vector per pose.  Serial chains, closed-loop
mechanisms and plain user functions are all built on the :class:`Mechanism`
protocol below.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Literal, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validation import finite_array, finite_vector
from .errors import InputError

__all__ = [
    "FunctionMechanism",
    "Mechanism",
    "Output",
    "Poses",
    "Variable",
    "Variation",
    "nominal_values",
]

Variation = Literal["absolute", "relative"]
"""How a variation is measured: ``absolute`` (δv) or ``relative`` to nominal (δv / v)."""

_VARIATIONS = ("absolute", "relative")


@dataclass(frozen=True)
class Variable:
    """A named scalar quantity of a mechanism: a design variable or a design parameter.

    Parameters
    ----------
    name : str
        Identifier used in tables and results (``"l1"``, ``"F0"``).
    nominal : float
        Nominal value, in SI units.
    unit : str
        SI unit of the value (``"m"``, ``"kg"``, ``"rad"``).
    bounds : tuple of float
        Lower and upper bound for dimensioning; infinite when free.
    variation : {"absolute", "relative"}
        Whether variations of this quantity are measured as δv or as δv/v.
    """

    name: str
    nominal: float
    unit: str = ""
    bounds: tuple[float, float] = (-np.inf, np.inf)
    variation: Variation = "absolute"

    def __post_init__(self) -> None:
        if not self.name:
            raise InputError("a variable needs a non-empty name")
        if not np.isfinite(self.nominal):
            raise InputError(f"nominal value of {self.name!r} is {self.nominal!r}; must be finite")
        lo, hi = self.bounds
        if not lo <= hi:
            raise InputError(f"bounds of {self.name!r} are {self.bounds}; lower must be <= upper")
        if self.variation not in _VARIATIONS:
            raise InputError(
                f"variation of {self.name!r} is {self.variation!r}; use 'absolute' or 'relative'"
            )
        if self.variation == "relative" and self.nominal == 0.0:
            raise InputError(f"{self.name!r} has a relative variation but a nominal value of 0")

    @property
    def variation_symbol(self) -> str:
        """How the variation is written in a table: ``δl1`` or ``δF0/F0``."""
        if self.variation == "relative":
            return f"δ{self.name}/{self.name}"
        return f"δ{self.name}"


@dataclass(frozen=True)
class Output:
    """One component of the performance vector ``f`` (e.g. ``x`` of the end effector)."""

    name: str
    unit: str = ""
    variation: Variation = "absolute"

    def __post_init__(self) -> None:
        if self.variation not in _VARIATIONS:
            raise InputError(
                f"variation of output {self.name!r} is {self.variation!r}; "
                "use 'absolute' or 'relative'"
            )


@dataclass(frozen=True)
class Poses:
    """The poses (configurations) at which a mechanism's performance is evaluated.

    Parameters
    ----------
    values : array_like, shape (k, d)
        One row per pose; ``d`` may be 0 for a mechanism with a single operating
        point (the damper).
    labels : sequence of str, optional
        One label per pose; ``P1 … Pk`` by default.
    coordinates : sequence of str, optional
        Names of the ``d`` columns (``theta1``, ``theta2``).
    """

    values: NDArray[np.float64]
    labels: tuple[str, ...] = ()
    coordinates: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        raw = np.asarray(self.values, dtype=float)
        if raw.ndim != 2:
            raise InputError(
                f"poses must be a 2-D array (one row per pose), got shape {raw.shape}; "
                "for k poses of one coordinate use shape (k, 1)"
            )
        arr = finite_array(raw, "poses", 2)
        arr.setflags(write=False)
        object.__setattr__(self, "values", arr)
        k, d = arr.shape
        if k == 0:
            raise InputError("a mechanism needs at least one pose")
        labels = tuple(self.labels) or tuple(f"P{i + 1}" for i in range(k))
        if len(labels) != k:
            raise InputError(f"{len(labels)} pose labels given for {k} poses")
        object.__setattr__(self, "labels", labels)
        coords = tuple(self.coordinates) or tuple(f"q{j + 1}" for j in range(d))
        if len(coords) != d:
            raise InputError(f"{len(coords)} coordinate names given for {d} pose columns")
        object.__setattr__(self, "coordinates", coords)

    def __len__(self) -> int:
        return self.values.shape[0]

    @classmethod
    def single(cls, label: str = "nominal") -> Poses:
        """One operating point with no coordinates (a mechanism that does not move)."""
        return cls(np.zeros((1, 0)), labels=(label,))

    def reordered(self, order: Sequence[int]) -> Poses:
        """The same poses in another order."""
        idx = np.asarray(order, dtype=int)
        return Poses(self.values[idx], tuple(self.labels[i] for i in idx), self.coordinates)

    def __repr__(self) -> str:
        return (
            f"Poses({len(self)} poses: {', '.join(self.labels[:6])}{' …' if len(self) > 6 else ''})"
        )


@runtime_checkable
class Mechanism(Protocol):
    """What mechtol needs to know about a mechanism.

    ``performance`` is vectorised over poses: it returns an array of shape
    ``(k, n)`` for ``k`` poses and ``n`` outputs.  A mechanism may also define
    ``jacobian(x, p, poses, wrt)`` returning the analytic sensitivity Jacobian
    ``∂f/∂x`` (``wrt="variables"``) or ``∂f/∂p`` (``wrt="parameters"``) with shape
    ``(k, n, l)``, in absolute units; mechtol applies relative scaling itself.
    """

    @property
    def variables(self) -> tuple[Variable, ...]: ...

    @property
    def parameters(self) -> tuple[Variable, ...]: ...

    @property
    def outputs(self) -> tuple[Output, ...]: ...

    @property
    def poses(self) -> Poses: ...

    def performance(
        self, x: NDArray[np.float64], p: NDArray[np.float64], poses: NDArray[np.float64]
    ) -> NDArray[np.float64]: ...


JacobianFunction = Callable[
    [NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]
]


@dataclass(frozen=True)
class FunctionMechanism:
    """A mechanism given by a user performance function (and optional Jacobians).

    Parameters
    ----------
    name : str
        Name shown in results.
    variables, parameters : tuple of Variable
        Design variables ``x`` and design parameters ``p``.
    outputs : tuple of Output
        Components of ``f``.
    poses : Poses
        Where the mechanism is evaluated.
    function : callable
        ``function(x, p, poses) -> (k, n)`` array.  It may accept complex ``x``
        and ``p`` (enables the complex-step Jacobian).
    jacobian_x, jacobian_p : callable, optional
        Analytic ``∂f/∂x`` and ``∂f/∂p``, each ``(x, p, poses) -> (k, n, l)``.

    Examples
    --------
    >>> import numpy as np
    >>> from mechtol import FunctionMechanism, Variable, Output, Poses, sensitivity
    >>> lever = FunctionMechanism(
    ...     name="lever",
    ...     variables=(Variable("a", 2.0, "m"), Variable("b", 1.0, "m")),
    ...     parameters=(),
    ...     outputs=(Output("y", "m"),),
    ...     poses=Poses.single(),
    ...     function=lambda x, p, q: np.array([[x[0] * x[1]]]),
    ... )
    >>> sensitivity(lever).jacobians[0].round(6).tolist()
    [[1.0, 2.0]]
    """

    name: str
    variables: tuple[Variable, ...]
    parameters: tuple[Variable, ...]
    outputs: tuple[Output, ...]
    poses: Poses
    function: JacobianFunction = field(repr=False)
    jacobian_x: JacobianFunction | None = field(default=None, repr=False)
    jacobian_p: JacobianFunction | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "variables", tuple(self.variables))
        object.__setattr__(self, "parameters", tuple(self.parameters))
        object.__setattr__(self, "outputs", tuple(self.outputs))
        names = [v.name for v in (*self.variables, *self.parameters)]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise InputError(f"{self.name}: duplicate variable names {sorted(dup)}")
        if not self.outputs:
            raise InputError(f"{self.name}: a mechanism needs at least one output")

    def performance(
        self, x: NDArray[np.float64], p: NDArray[np.float64], poses: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Evaluate ``f(x, p, poses)``, shape ``(k, n)``."""
        return np.asarray(self.function(x, p, poses))

    def jacobian(
        self,
        x: NDArray[np.float64],
        p: NDArray[np.float64],
        poses: NDArray[np.float64],
        wrt: str,
    ) -> NDArray[np.float64] | None:
        """Analytic Jacobian ``∂f/∂x`` or ``∂f/∂p`` if one was given, else ``None``."""
        fn = self.jacobian_x if wrt == "variables" else self.jacobian_p
        return None if fn is None else np.asarray(fn(x, p, poses), dtype=float)


def nominal_values(variables: Sequence[Variable], values: ArrayLike | None, what: str) -> NDArray:
    """Return ``values`` checked against ``variables``, or their nominal values."""
    if values is None:
        return np.array([v.nominal for v in variables], dtype=float)
    names = ", ".join(v.name for v in variables)
    arr = finite_vector(values, what)
    if arr.size != len(variables):
        raise InputError(
            f"{what} must have {len(variables)} entries ({names}), got {arr.size}: {arr.tolist()}"
        )
    return arr
