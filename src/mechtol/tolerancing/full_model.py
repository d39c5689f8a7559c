"""A box whose full model stays within C: the synthesis bound lowered by what the full model
adds to the linearised one (a calibrated robot's second-order excess, docs/calibration.md)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..errors import InputError, SolverError
from .box import InfeasibleToleranceError, ToleranceBox
from .problem import ToleranceProblem
from .synthesis import synthesize_tolerances
from .validation import validate_box

__all__ = ["FullModelExcess", "within_full_model"]


class FullModelExcess(InputError):
    """The full model exceeds C by ``worst`` (× C) whatever the synthesis bound: the excess
    does not shrink with the table (the bound reached the minima)."""

    def __init__(self, worst: float) -> None:
        super().__init__(f"the full model exceeds C by {100 * (worst - 1):.3g} % whatever the "
                         "table within the minima")  # fmt: skip
        self.worst = worst


def within_full_model(problem: ToleranceProblem, box: ToleranceBox, method: str = "exact",
                      options=None, rounds: int = 6) -> ToleranceBox:  # fmt: skip
    """``box``, or the box of a lower synthesis bound, whose full-model worst (each pose's
    worst corners, :func:`~.validation.validate_box`) is within C.

    The excess of a calibrated robot is mostly the second-order effect of large identified
    deviations, which does not shrink with the bound: the worst is close to ``a + b f`` in
    the bound's factor ``f``, so a proportional step, then secant steps, aim a little below
    C; a bound the minima exceed (or where the solver stalls) is bisected back.

    Raises
    ------
    FullModelExcess
        When the bound reaches the minima and the full model still exceeds C, or it still
        does after ``rounds``.
    """
    C = problem.accuracy.bound
    seen, floor = [(1.0, validate_box(problem, box).worst_nonlinear)], 0.0
    for _ in range(rounds):
        last, worst = seen[-1]
        if worst <= 1.0:
            return box
        # a little below C: the issued table's corner search may find a little more
        f = max(_next_factor(seen, target=0.993), (floor + last) / 2)
        while True:
            acc = replace(problem.accuracy, bound=tuple(np.atleast_1d(C) * f)
                          if isinstance(C, tuple) else C * f)  # fmt: skip
            try:
                box = synthesize_tolerances(problem.with_accuracy(acc), method=method,
                                            options=options)  # fmt: skip
                break
            except (InfeasibleToleranceError, SolverError):  # the minima alone exceed this
                floor, f = f, (f + last) / 2  # bound, or nearly (the solver stalls there)
                if last - floor < 0.005 * last:  # at the minima and still above C
                    raise FullModelExcess(worst) from None
        seen.append((f, validate_box(problem, box).worst_nonlinear))
    if seen[-1][1] > 1.0:  # the rounding's step-down cannot lower what the bound did not
        raise FullModelExcess(seen[-1][1])
    return box


def _next_factor(seen: list[tuple[float, float]], target: float) -> float:
    """The bound's next factor: proportional from one point, then the secant of the last
    two (clamped to shrink, at most fivefold a step)."""
    f1, w1 = seen[-1]
    if len(seen) == 1 or seen[-2][1] <= w1:
        return f1 * target / w1
    f0, w0 = seen[-2]
    slope = (w0 - w1) / (f0 - f1)
    return float(np.clip(f1 + (target - w1) / slope, f1 / 5, f1 * target / w1))
