"""A region of poses: a box of joint values, ``lo ≤ q ≤ hi`` (rad or m), a joint fixed by
``lo = hi``."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError

__all__ = ["Region"]


@dataclass(frozen=True)
class Region:
    """A joint box ``lo ≤ q ≤ hi`` in SI units (rad for a revolute joint, m for a prismatic
    one); ``lo[i] = hi[i]`` fixes joint ``i``.

    Parameters
    ----------
    lo, hi : array_like, shape (dof,)
        Lower and upper joint values.

    Examples
    --------
    >>> r = Region.of([[0, 90], [30, 30]], angle_unit="deg")
    >>> r.varying, r.center.round(4).tolist()
    ((0,), [0.7854, 0.5236])
    """

    lo: NDArray[np.float64]
    hi: NDArray[np.float64]

    def __post_init__(self) -> None:
        lo = np.array(self.lo, dtype=float).ravel()
        hi = np.array(self.hi, dtype=float).ravel()
        if lo.shape != hi.shape or lo.size == 0:
            raise InputError(f"region: lo {lo.tolist()} and hi {hi.tolist()} need one value "
                             "per joint each")  # fmt: skip
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            raise InputError(f"region: ranges must be finite, got {np.c_[lo, hi].tolist()}")
        bad = np.flatnonzero(lo > hi)
        if bad.size:
            i = int(bad[0])
            raise InputError(f"region: joint {i + 1} range [{lo[i]:g}, {hi[i]:g}] has low > high")
        lo.setflags(write=False)
        hi.setflags(write=False)
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)

    @classmethod
    def of(
        cls,
        ranges: ArrayLike,
        *,
        angle_unit: str = "rad",
        joint_types: Sequence[str] | None = None,
    ) -> Region:
        """The region of ``ranges`` ``[[lo, hi], …]`` (one row per joint), revolute joints in
        ``angle_unit`` (``"rad"`` or ``"deg"``), prismatic ones in m.

        Parameters
        ----------
        ranges : array_like, shape (dof, 2)
            One ``[lo, hi]`` per joint.
        angle_unit : {"rad", "deg"}
            Unit of the revolute ranges.
        joint_types : sequence of {"revolute", "prismatic"}, optional
            The chain's joint types (all revolute when omitted).
        """
        R = np.asarray(ranges, dtype=float)
        if R.ndim != 2 or R.shape[1] != 2:
            raise InputError(f"region ranges must be [[lo, hi], …], got {R.tolist()}")
        if angle_unit not in ("rad", "deg"):
            raise InputError(f"angle_unit={angle_unit!r}; use 'rad' or 'deg'")
        types = tuple(joint_types) if joint_types is not None else ("revolute",) * len(R)
        if len(types) != len(R):
            raise InputError(f"region: {len(R)} ranges for {len(types)} joints")
        k = np.pi / 180 if angle_unit == "deg" else 1.0
        scale = np.array([k if t == "revolute" else 1.0 for t in types])
        return cls(R[:, 0] * scale, R[:, 1] * scale)

    @property
    def dof(self) -> int:
        """Number of joints."""
        return self.lo.size

    @property
    def center(self) -> NDArray[np.float64]:
        """Middle of the box."""
        return (self.lo + self.hi) / 2

    @property
    def varying(self) -> tuple[int, ...]:
        """Indices of the joints that are not fixed."""
        return tuple(int(i) for i in np.flatnonzero(self.hi > self.lo))

    def sample(self, count: int, rng: np.random.Generator | int | None = None) -> NDArray:
        """``count`` poses drawn uniformly in the box, shape ``(count, dof)``."""
        gen = np.random.default_rng(rng)
        return self.lo + gen.random((int(count), self.dof)) * (self.hi - self.lo)

    def check(self, dof: int) -> None:
        """Refuse a region that does not fit a mechanism of ``dof`` joints."""
        if self.dof != dof:
            raise InputError(f"region has {self.dof} joint ranges for a mechanism of {dof} joints")

    def to_dict(self) -> dict[str, list[list[float]]]:
        """``{"ranges": [[lo, hi], …]}`` (SI)."""
        return {"ranges": np.c_[self.lo, self.hi].tolist()}
