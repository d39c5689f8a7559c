"""What the papers' cases share about their design sensitivity ellipsoids."""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import NDArray

from mechtol.reproduction import Comparison, below, compare_claim


def intersection_row(J: NDArray, source: str = "sec. 4") -> Comparison:
    """Caro et al. sec. 4: "the design sensitivity ellipsoids intersect at 2^l points" (a
    unit variation of one variable moves the end effector by one).  ``J`` (k, m, l): the
    poses' Jacobians.  The ±e_i (2l points) lie on every ellipsoid when the columns are unit
    vectors; two distinct ellipses (l = 2) meet only there, 4 = 2^2 points, but for l ≥ 3 the
    ellipsoids share curves, e.g. the circles of a coordinate plane where every JᵀJ has a
    zero off-diagonal entry."""
    S = np.einsum("kmi,kmj->kij", J, J)
    k, l = S.shape[0], S.shape[1]
    unit = float(np.abs(np.diagonal(S, axis1=1, axis2=2) - 1).max())
    planes = [(a, b) for a, b in itertools.combinations(range(l), 2)
              if np.abs(S[:, a, b]).max() < 1e-12]  # fmt: skip
    t = np.linspace(0, 2 * np.pi, 181)
    on = 0.0
    for a, b in planes:  # |u| = 1 in the plane of e_a, e_b: uᵀSu = 1 at every pose
        u = np.zeros((len(t), l))
        u[:, a], u[:, b] = np.cos(t), np.sin(t)
        on = max(on, float(np.abs(np.einsum("ti,kij,tj->kt", u, S, u) - 1).max()))
    points = f"the 2l = {2 * l} points ±e_i lie on every ellipsoid (||J e_i| − 1| {below(unit)})"
    if planes:
        circles = ", ".join(f"(u{a + 1}, u{b + 1})" for a, b in planes)
        found = (f"{points}; beyond them the {k} ellipsoids share the circles |u| = 1 in the "
                 f"planes {circles} (|uᵀJᵀJu − 1| {below(on)}): curves, not {2**l} points")
    else:
        found = f"{points}; distinct ellipses meet only there: {2 * l} = 2^{l} points"
    holds = unit < 1e-12 and not planes and 2 * l == 2**l
    return compare_claim("the design sensitivity ellipsoids intersect at 2^l points",
                         f"2^l = {2**l} points (l = {l})", found, holds, source=source,
                         value=float(2 * l),
                         note="" if holds else "the unit variations give 2l points, not 2^l; "
                         "for l ≥ 3 the ellipsoids of several poses meet along curves")  # fmt: skip
