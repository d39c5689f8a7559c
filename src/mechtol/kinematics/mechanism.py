"""A serial chain seen as a mechanism: chosen geometric parameters are the design variables,
the tool position (and optionally its small rotation, as a length) is the performance."""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..model import Output, Poses, Variable
from .chains import Chain

__all__ = ["ChainMechanism"]

_AXES = ("x", "y", "z")


@dataclass(frozen=True)
class ChainMechanism:
    """A :class:`~mechtol.Chain` seen as a :class:`~mechtol.Mechanism`.

    The design variables are chosen geometric parameters of the chain (possibly
    renamed, e.g. ``l1`` for ``d2``); the performance is the end-effector
    position along ``axes`` at each pose (joint values).

    Parameters
    ----------
    chain : Chain
        The chain (from a DH or modified-DH table, or a URDF).
    variables_map : mapping of str to str
        ``{variable name: chain parameter}``, e.g. ``{"l1": "d2", "l2": "dE"}``.
    poses : Poses
        Joint values, one row per pose.
    axes : str
        Which position components are performances (``"xy"`` for a planar arm).
    unit : str
        Length unit of the chain (SI: ``"m"``).
    orientation_scale : float, optional
        Also make the tool's small rotation a performance, as three rows ``L δω`` (m) with
        this length ``L``, so that units are never mixed.
    """

    chain: Chain
    variables_map: Mapping[str, str]
    poses: Poses
    axes: str = "xyz"
    unit: str = "m"
    orientation_scale: float | None = None

    def __post_init__(self) -> None:
        if not self.variables_map:
            raise InputError(f"{self.chain.name}: choose at least one design variable")
        self.chain._check_names(list(self.variables_map.values()))
        bad = [a for a in self.axes if a not in _AXES]
        if bad or not self.axes:
            raise InputError(f"axes={self.axes!r}; use a subset of 'xyz'")
        if self.orientation_scale is not None and (
            not np.isfinite(self.orientation_scale) or self.orientation_scale <= 0
        ):
            raise InputError(
                f"orientation_scale={self.orientation_scale!r}: give a positive length (m)"
            )
        if self.poses.values.shape[1] != self.chain.dof:
            raise InputError(
                f"{self.chain.name}: poses need {self.chain.dof} joint values, "
                f"got {self.poses.values.shape[1]}"
            )

    @property
    def name(self) -> str:
        """Name of the chain."""
        return self.chain.name

    @functools.cached_property
    def variables(self) -> tuple[Variable, ...]:
        """Design variables: the selected geometric parameters with their nominal values
        (built once: the full model's inner loops read them)."""
        out = []
        for vname, key in self.variables_map.items():
            unit = "rad" if self.chain.is_angle(key) else self.unit
            out.append(Variable(vname, self.chain.parameter(key), unit))
        return tuple(out)

    @property
    def parameters(self) -> tuple[Variable, ...]:
        """A bare chain has no design parameters (p is empty)."""
        return ()

    @property
    def outputs(self) -> tuple[Output, ...]:
        """End-effector position components (then ``Lωx, Lωy, Lωz`` with an orientation scale)."""
        out = tuple(Output(f"E{a}", self.unit) for a in self.axes)
        if self.orientation_scale is not None:
            out += tuple(Output(f"Lω{a}", self.unit) for a in _AXES)
        return out

    def _overrides(self, x: NDArray) -> dict[str, float]:
        return dict(zip(self.variables_map.values(), (float(v) for v in x)))

    @property
    def _rows(self) -> list[int]:
        return [_AXES.index(a) for a in self.axes]

    def _evaluate(self, Q: NDArray, over: Mapping[str, ArrayLike], R0: NDArray | None) -> NDArray:
        """Position rows at joint values ``Q`` (+ ``L δω`` from the nominal frames ``R0``)."""
        if self.orientation_scale is None:
            return self.chain.forward(Q, over)[:, self._rows]
        from scipy.spatial.transform import Rotation

        p, R = self.chain.pose(Q, over)
        w = Rotation.from_matrix(R @ np.swapaxes(R0, 1, 2)).as_rotvec()
        return np.hstack([p[:, self._rows], self.orientation_scale * w])

    def _nominal_frames(self, poses: NDArray) -> NDArray | None:
        return None if self.orientation_scale is None else self.chain.pose(poses)[1]

    def performance(self, x: NDArray, p: NDArray, poses: NDArray) -> NDArray:
        """End-effector position at each pose, shape ``(k, len(axes))`` (+ 3 with orientation)."""
        return self._evaluate(poses, self._overrides(x), self._nominal_frames(poses))

    def performance_paired(self, X: NDArray, p: NDArray, poses: NDArray) -> NDArray:
        """Performance of design ``X[k]`` at pose ``k`` (one design per pose): (k, n)."""
        over = {key: X[:, j] for j, key in enumerate(self.variables_map.values())}
        return self._evaluate(poses, over, self._nominal_frames(poses))

    def performance_batch(self, X: NDArray, p: NDArray, poses: NDArray) -> NDArray:
        """Performance of many designs ``X`` (m, l) at every pose in one call: (m, k, n)."""
        from .grid import forward_grid

        designs = {key: X[:, j] for j, key in enumerate(self.variables_map.values())}
        rot = self.orientation_scale is not None
        P, R = forward_grid(self.chain, np.asarray(poses, float), designs, rotation=rot)
        if not rot:
            return P[:, :, self._rows]
        from scipy.spatial.transform import Rotation

        R0 = self._nominal_frames(poses)
        w = Rotation.from_matrix((R @ np.swapaxes(R0, 1, 2)[None]).reshape(-1, 3, 3)).as_rotvec()
        return np.concatenate([P[:, :, self._rows], self.orientation_scale * w.reshape(
            len(X), len(poses), 3)], axis=2)  # fmt: skip

    def stream_positions(self, X: NDArray, poses: NDArray, consume) -> bool:
        """The tool positions of designs ``X`` (m, l) at ``poses``, handed to ``consume(a, b,
        c0, c1, P)`` slice by slice (:func:`~mechtol.kinematics.grid.position_blocks`; ``P``
        is scratch of shape ``(b - a, c1 - c0, 3)``); False, and nothing handed over, when the
        chain has no such path (orientation rows, an axis off the coordinate axes)."""
        from .grid import coordinate_axes, position_blocks

        if self.orientation_scale is not None or not coordinate_axes(self.chain):
            return False
        designs = {key: X[:, j] for j, key in enumerate(self.variables_map.values())}
        position_blocks(self.chain, np.asarray(poses, float), designs, consume)
        return True

    def jacobian(self, x: NDArray, p: NDArray, poses: NDArray, wrt: str) -> NDArray | None:
        """Analytic ``∂E/∂x`` (the chain has no design parameters)."""
        names = list(self.variables_map.values())
        if self.orientation_scale is None:
            J = self.chain.parameter_jacobian(poses, names, self._overrides(x))
            return J[:, self._rows, :]
        J = self.chain.parameter_jacobian(
            poses, names, self._overrides(x), orientation_scale=self.orientation_scale
        )
        return J[:, [*self._rows, 3, 4, 5], :]

    def with_poses(self, poses: Poses) -> ChainMechanism:
        """The same mechanism at other poses."""
        return ChainMechanism(
            self.chain, self.variables_map, poses, self.axes, self.unit, self.orientation_scale
        )
