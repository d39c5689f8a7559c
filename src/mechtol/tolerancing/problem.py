"""The tolerance problem, built once: what every tolerancing verb needs, computed once.

A :class:`ToleranceProblem` holds the per-pose sensitivity Jacobians, the names, units,
nominal values and variation kinds of their columns, the poses (labels and joint values),
the accuracy requirement and, computed on first use and kept, the candidate worst corners
of every pose (:mod:`mechtol.tolerancing.corners`; they do not depend on the tolerances).
Synthesis, worst case, full-model validation, Monte Carlo and the comparison of methods
all take it, so a study builds it once and every verb reuses its corners.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields, replace
from typing import TypeVar, Unpack

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validation import finite_array, finite_vector, frozen
from ..design.sensitivity import Sensitivity, checked_jacobians
from ..errors import InputError
from ..model import Mechanism, Poses
from .accuracy import Accuracy
from .constraints import ConstraintKeywords, Constraints
from .corners import (
    AngularSweep,
    all_corners,
    candidate_corners,
    candidate_corners_batch,
    zonotope_bound,
)

T = TypeVar("T")

__all__ = ["BRUTE_FORCE_UP_TO", "SWEEP_FROM", "ToleranceProblem"]

BRUTE_FORCE_UP_TO = 4  # variables: up to 2^3 corners per pose, every corner is a candidate
# rows from which the worst corners are found by sweeping (corners.AngularSweep) instead of from the
# enumerated cells: on PUMA 560 (2,000 poses) the enumeration cost ~5x the sweep's set-up and
# ~25x one of its evaluations, and a study of many poses evaluates few boxes; a small one
# keeps its cells for its many verbs
SWEEP_FROM = 500
# rows evaluated first when looking for the leading rows: enough to hold the largest error
_FIRST = 64


def shared_corners(corners) -> NDArray | None:
    """The one candidate set of every row when they are all the same array (brute force)."""
    first = corners[0]
    return first if all(S is first for S in corners) else None


def corner_norms(V: NDArray, S: NDArray, d: NDArray) -> NDArray:
    """``‖V_q (s ∘ d)‖`` for every row ``q`` and corner ``s`` of one shared set: (rows, m)."""
    E = V @ (S * d).T  # (rows, outputs, m): one BLAS product (einsum's path search cost more)
    return np.sqrt(np.einsum("qrm,qrm->qm", E, E))



@dataclass(frozen=True, eq=False)
class ToleranceProblem:
    """Per-pose Jacobians with everything that names them, the requirement, the corners.

    Build one with :meth:`of` from a mechanism, a :class:`~mechtol.Sensitivity` or a
    Jacobian array; every tolerancing verb accepts it in place of those.

    Attributes
    ----------
    jacobians : ndarray, shape (k, n, l)
        ``∂f/∂v_j`` per pose, in SI units of the outputs per unit of each variation
        ``v_j``: ``δx_j`` (SI unit of the variable) for an absolute variable, ``δx_j/x_j``
        (unit ``1``) for a relative one; not normalised by the bound.
    names : tuple of str
        The variables (columns), as the mechanism names them.
    units : tuple of str
        Units of their tolerances: the variable's SI unit, ``"1"`` for a relative one.
    nominal : ndarray, shape (l,)
        Nominal values (SI units of the variables).
    variations : tuple of {"absolute", "relative"}
        How each variation is measured.
    outputs : tuple of str
        The performance components (rows).
    poses : Poses
        Pose labels and joint values (no coordinates for a bare Jacobian array).
    accuracy : Accuracy
        The requirement ``‖W δf‖ ≤ C`` (or per axis) at every pose.
    mechanism : Mechanism or None
        The full model, for full-model validation and Monte Carlo (None when the problem
        was built from a Sensitivity or an array).

    Examples
    --------
    >>> import numpy as np
    >>> from mechtol import ToleranceProblem, synthesize_tolerances
    >>> problem = ToleranceProblem.of(np.array([[[1.0, 0.5], [0.0, 1.0]]]), 1e-3)
    >>> problem
    ToleranceProblem(1 poses × 2 outputs × 2 variables x1, x2; C = 0.001)
    >>> synthesize_tolerances(problem).tolerances.round(6)
    array([0.000588, 0.000526])
    """

    jacobians: NDArray[np.float64]
    names: tuple[str, ...]
    units: tuple[str, ...]
    nominal: NDArray[np.float64]
    variations: tuple[str, ...]
    outputs: tuple[str, ...]
    poses: Poses
    accuracy: Accuracy
    mechanism: Mechanism | None = None
    constraints: Constraints = field(default_factory=Constraints, repr=False)
    _cache: dict = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self) -> None:
        J = finite_array(np.asarray(self.jacobians, dtype=float), "Jacobians", 3)
        k, n, l = J.shape
        if k == 0:
            raise InputError("the pose set is empty: give at least one pose")
        if n == 0 or l == 0:
            raise InputError(f"the Jacobians have {n} outputs and {l} variables: give at least one "
                             "of each")  # fmt: skip
        object.__setattr__(self, "jacobians", frozen(J))
        object.__setattr__(self, "nominal", frozen(self.nominal))
        for what in ("names", "units", "variations", "nominal"):
            if len(getattr(self, what)) != l:
                raise InputError(f"{len(getattr(self, what))} {what} given for {l} variables")
        if len(set(self.names)) != l:
            raise InputError(f"variable names must be distinct, got {list(self.names)}")
        if len(self.outputs) != n:
            raise InputError(f"{len(self.outputs)} output names given for {n} outputs")
        if len(self.poses) != k:
            raise InputError(f"{len(self.poses)} poses given for {k} Jacobians")
        self.accuracy.check(n)
        scale = getattr(self.mechanism, "orientation_scale", None)
        if "orientation" in self.accuracy.labels and scale not in (None, 1.0):
            raise InputError(
                f"an orientation bound is in rad, but the mechanism's rotation rows are "
                f"L·δω with L = {scale:g} m: build it with orientation_scale=1"
            )

    # ------------------------------------------------------------------ construction
    @classmethod
    def of(
        cls,
        source: ToleranceProblem | Mechanism | Sensitivity | ArrayLike,
        bound: float | Accuracy | None = None,
        *,
        names: Sequence[str] | None = None,
        mechanism: Mechanism | None = None,
    ) -> ToleranceProblem:
        """The problem of a mechanism (at its poses), a Sensitivity, or Jacobians ``(k, n, l)``.

        Parameters
        ----------
        source : ToleranceProblem, Mechanism, Sensitivity or array_like
            A problem (returned as it is, or with the new ``bound``), a mechanism (its
            sensitivity is computed here, once), a sensitivity already computed, or the
            Jacobians (``(n, l)`` for one pose): unitless variables ``x1 … xl`` of nominal
            value 1 at poses ``P1 … Pk``.
        bound : float or Accuracy
            The requirement; optional only when ``source`` is a problem.
        names : sequence of str, optional
            Variable names for an array source.
        mechanism : Mechanism, optional
            The full model of a Sensitivity source (the mechanism it was computed from), for
            full-model validation without computing the sensitivity twice.
        """
        if isinstance(source, ToleranceProblem):
            return source if bound is None else source.with_accuracy(bound)
        if bound is None:
            raise InputError("give the accuracy bound C (a number in SI units or an Accuracy)")
        acc = Accuracy.of(bound)
        if isinstance(source, Sensitivity):
            if mechanism is not None and tuple(source.variables) != tuple(mechanism.variables):
                raise InputError(
                    "the sensitivity's columns are not the mechanism's design variables (a "
                    "wrt='parameters' or 'all' sensitivity): the full model cannot be checked "
                    "against it"
                )
            return cls._from_sensitivity(source, acc, mechanism)
        if isinstance(source, Mechanism):
            outputs = tuple(o.name for o in source.outputs)
            return cls._of_variables(checked_jacobians(source), tuple(source.variables),
                                     outputs, source.poses, acc, source)  # fmt: skip
        J = np.asarray(source, dtype=float)
        J = J[None] if J.ndim == 2 else J
        J = finite_array(J, "Jacobians", 3)
        if J.shape[0] == 0:
            raise InputError("the pose set is empty: give at least one pose")
        k, n, l = J.shape
        labels = tuple(names) if names is not None else tuple(f"x{i + 1}" for i in range(l))
        return cls(
            J, labels, ("",) * l, np.ones(l), ("absolute",) * l,
            tuple(f"f{i + 1}" for i in range(n)), Poses(np.zeros((k, 0))), acc,
        )  # fmt: skip

    @classmethod
    def _from_sensitivity(
        cls, s: Sensitivity, acc: Accuracy, mechanism: Mechanism | None
    ) -> ToleranceProblem:
        if not s.variables:
            raise InputError(
                f"the sensitivity of {s.mechanism} does not carry its variables; "
                "compute it with mechtol.sensitivity"
            )
        return cls._of_variables(np.asarray(s.jacobians), tuple(s.variables), s.outputs,
                                 s.poses, acc, mechanism)  # fmt: skip

    @classmethod
    def _of_variables(cls, J, v, outputs, poses, acc, mechanism) -> ToleranceProblem:
        return cls(
            J,
            tuple(x.name for x in v),
            tuple("1" if x.variation == "relative" else x.unit for x in v),
            np.array([x.nominal for x in v]),
            tuple(x.variation for x in v),
            outputs,
            poses,
            acc,
            mechanism,
        )

    def with_accuracy(self, bound: float | Accuracy) -> ToleranceProblem:
        """The same problem under another requirement (the corners are kept when the
        weighting is the same: they do not depend on ``C``)."""
        acc = Accuracy.of(bound)
        if acc == self.accuracy:
            return self
        new = replace(self, accuracy=acc)
        if acc.same_directions(self.accuracy) and "corners" in self._cache:
            new._cache["corners"] = self._cache["corners"]
        return new

    def with_constraints(
        self, constraints: Constraints | None = None, **given: Unpack[ConstraintKeywords]
    ) -> ToleranceProblem:
        """The same problem with ``constraints`` (or those keywords) as its requirement
        beside the accuracy; everything derived from the Jacobians is shared, not recomputed.

        >>> import numpy as np
        >>> p = ToleranceProblem.of(np.eye(2), 1e-3).with_constraints(minimum=[1e-5, 0])
        >>> p.constraints.given
        ('minimum',)
        """
        c = Constraints.of(constraints, **given)
        if c is self.constraints:
            return self
        new = replace(self, constraints=c)
        object.__setattr__(new, "_cache", self._cache)  # the constraints derive nothing
        return new

    def at_poses(self, index: Sequence[int]) -> ToleranceProblem:
        """The same problem at some of its poses (their Jacobians, labels and, when the
        mechanism can move to other poses, its full model there); the others dropped.

        >>> import numpy as np
        >>> p = ToleranceProblem.of(np.array([np.eye(2), 2 * np.eye(2)]), 1e-3)
        >>> p.at_poses([1]).jacobians[0, 0, 0], p.at_poses([1]).poses.labels
        (np.float64(2.0), ('P2',))
        """
        idx = [int(i) for i in index]
        if idx == list(range(len(self.poses))):
            return self
        poses = self.poses.reordered(idx)
        mech = self.mechanism
        if mech is not None:
            if not hasattr(mech, "with_poses"):
                raise InputError(f"{type(mech).__name__} cannot move to other poses "
                                 "(no with_poses): the problem keeps all its poses")  # fmt: skip
            mech = mech.with_poses(poses)
        return replace(self, jacobians=self.jacobians[idx], poses=poses, mechanism=mech)

    def after_calibration(self, calibration) -> ToleranceProblem:
        """The problem of the robot after ``calibration`` (a
        :class:`~mechtol.tolerancing.calibration.Calibration`): residual Jacobians and the
        measurement noise as fixed tolerances; see :mod:`mechtol.tolerancing.calibration`."""
        from .calibration import after_calibration

        return after_calibration(self, calibration)

    # ------------------------------------------------------------------ derived data
    def memo(self, key: str, make: Callable[[], T]) -> T:
        """``make()`` computed once per problem and kept under ``key``: the arrays a verb
        derives from the problem (the validation's nominal state, its transposed rows)."""
        if key not in self._cache:
            self._cache[key] = make()
        return self._cache[key]

    @property
    def shape(self) -> tuple[int, int, int]:
        """``(poses, outputs, variables)``."""
        k, n, l = self.jacobians.shape
        return k, n, l

    @property
    def normalized(self) -> NDArray[np.float64]:
        """Jacobians of the weighted error divided by C: the requirement is ``‖M_k δv‖ ≤ 1``
        (per axis: ``|M_k δv|_i ≤ 1``)."""
        if "normalized" not in self._cache:
            self._cache["normalized"] = frozen(self.accuracy.transform(self.jacobians))
        return self._cache["normalized"]

    @property
    def virtual(self) -> NDArray[np.float64]:
        """One Euclidean requirement ``‖M_q δv‖ ≤ 1`` per row ``q``: :attr:`normalized`, or
        with separately bounded blocks (position and orientation) one row per (pose, block),
        pose-major (``q = pose · blocks + block``)."""
        if "virtual" not in self._cache:
            self._cache["virtual"] = frozen(self.accuracy.virtual(self.normalized))
        return self._cache["virtual"]

    @property
    def owner(self) -> NDArray[np.intp]:
        """The pose of each row of :attr:`virtual`."""
        return np.repeat(np.arange(len(self.jacobians)), self.accuracy.block_count)

    @property
    def corners(self) -> tuple[NDArray[np.int8], ...]:
        """Candidate worst corners of each row of :attr:`virtual` (one of each ± pair; one
        row per pose without blocks), computed once.

        With at most ``BRUTE_FORCE_UP_TO`` variables every corner is a candidate (brute force
        is cheaper than the enumeration).  Per-axis accuracy needs none (row ``i``'s worst
        corner is ``sign(M_i)``): then one placeholder row per pose.
        """
        if "corners" not in self._cache:
            M = self.virtual
            k, _, l = M.shape
            if self.accuracy.per_axis:
                cs = (np.ones((1, l), np.int8),) * k
            elif l <= BRUTE_FORCE_UP_TO:
                cs = (all_corners(l)[: 2 ** (l - 1)],) * k  # one of each ± pair
            else:
                cs = tuple(candidate_corners_batch(M))
            self._cache["corners"] = cs
        return self._cache["corners"]

    @property
    def angular_sweep(self) -> bool:
        """Whether the worst corners come from a :class:`~.corners.AngularSweep` (many rows, no
        brute force, Euclidean norms) rather than from :attr:`corners`."""
        k, _, l = self.virtual.shape
        return k >= SWEEP_FROM and l > BRUTE_FORCE_UP_TO and not self.accuracy.per_axis

    @property
    def all_corners_shared(self) -> bool:
        """Whether every row's candidates are all the corners (few variables): one product
        then evaluates every row, for less than bounding them (:meth:`rows_reaching`)."""
        if "shared" not in self._cache:
            shared = not (self.angular_sweep or self.accuracy.per_axis)
            self._cache["shared"] = shared and shared_corners(self.corners) is not None
        return self._cache["shared"]

    def rows_reaching(self, tolerances: ArrayLike, level: float) -> NDArray[np.intp]:
        """The rows of :attr:`virtual` whose worst error / C may reach ``level``: those whose
        upper bound (:meth:`upper_bounds`) does, or every row where that is cheaper."""
        if self.all_corners_shared:
            return np.arange(len(self.virtual))
        return np.flatnonzero(self.upper_bounds(tolerances, level) >= level)

    def worst_rows(
        self, tolerances: ArrayLike, rows: ArrayLike | None = None
    ) -> tuple[NDArray, NDArray[np.int8]]:
        """Exact worst error / C and corner of the given rows of :attr:`virtual` (all by
        default): ``(m,)``, ``(m, l)``; Euclidean norms only."""
        d = self.check_tolerances(tolerances)
        V = self.virtual
        rows = np.arange(len(V)) if rows is None else np.asarray(rows, dtype=np.intp)
        if self.angular_sweep:
            if "sweep" not in self._cache:
                self._cache["sweep"] = AngularSweep(V)
            return self._cache["sweep"].worst(d, rows)
        if self.all_corners_shared:  # one candidate set for every row: one product
            S = self.corners[0]
            E = corner_norms(V[rows], S, d)
            idx = np.argmax(E, axis=1)
            return E[np.arange(len(rows)), idx], S[idx]
        errs, out = np.empty(len(rows)), np.empty((len(rows), V.shape[2]), np.int8)
        for n, q in enumerate(rows):  # ragged candidate sets: a product per row
            S = self.corners[q]
            e = np.linalg.norm(S @ (V[q] * d).T, axis=1)
            i = int(np.argmax(e))
            errs[n], out[n] = e[i], S[i]
        return errs, out

    def leading_rows(
        self, tolerances: ArrayLike, rtol: float = 0.0, first: ArrayLike = ()
    ) -> tuple[NDArray[np.intp], NDArray, NDArray[np.int8]]:
        """The rows of :attr:`virtual` whose exact worst error / C is within ``rtol`` of the
        largest over all rows (ascending), their errors and corners; Euclidean norms only.

        The rows in ``first`` (by default those of largest upper bound) are evaluated, then
        only the rows whose upper bound (:meth:`upper_bounds`) reaches ``1 - rtol`` times
        their largest error: the others cannot lead.
        """
        d = self.check_tolerances(tolerances)
        if self.all_corners_shared:  # every row in one product
            err, S = self.worst_rows(d)
            lead = np.flatnonzero(err >= err.max() * (1 - rtol))
            return lead, err[lead], S[lead]
        first = np.unique(np.asarray(first, dtype=np.intp))
        if not first.size:
            first = np.argsort(-self.upper_bounds(d))[:_FIRST]
        err, S = self.worst_rows(d, first)
        limit = float(err.max()) * (1 - rtol) if err.size else -1.0
        more = np.setdiff1d(self.rows_reaching(d, limit), first)
        err2, S2 = self.worst_rows(d, more)
        rows, err, S = np.r_[first, more], np.r_[err, err2], np.concatenate([S, S2])
        lead = err >= err.max() * (1 - rtol)
        order = np.argsort(rows[lead])
        return rows[lead][order], err[lead][order], S[lead][order]

    def leading_poses(
        self, tolerances: ArrayLike, rtol: float = 0.0
    ) -> tuple[NDArray[np.intp], NDArray, NDArray[np.int8]]:
        """The poses whose exact worst error / C (over their blocks) is within ``rtol`` of the
        largest (ascending), with that error and corner; all poses are evaluated only when
        the norms are per axis (:meth:`leading_rows`)."""
        if self.accuracy.per_axis:
            errs, cs = self.worst_corners(tolerances)
            lead = np.flatnonzero(errs >= errs.max() * (1 - rtol))
            return lead, errs[lead], cs[lead]
        rows, err, S = self.leading_rows(tolerances, rtol)
        pose = self.owner[rows]
        order = np.lexsort((-err, pose))  # each pose's worst block first
        top = order[np.r_[True, pose[order][1:] != pose[order][:-1]]]
        return pose[top], err[top], S[top]

    def row_corners(self, q: int) -> NDArray[np.int8]:
        """The candidate corners of one row of :attr:`virtual` (enumerated for that row alone
        when the problem sweeps)."""
        return candidate_corners(self.virtual[q]) if self.angular_sweep else self.corners[q]

    def upper_bounds(self, tolerances: ArrayLike, above: float | None = None) -> NDArray:
        """An upper bound of each row's worst error / C, in ``O(n² l)`` a row, tightened
        where it exceeds ``above`` (:func:`~.corners.zonotope_bound`)."""
        if "bound" not in self._cache:
            self._cache["bound"] = zonotope_bound(self.virtual)
        return self._cache["bound"](self.check_tolerances(tolerances), above)

    def worst_corners(self, tolerances: ArrayLike) -> tuple[NDArray, NDArray[np.int8]]:
        """Exact linearised worst error / C at each pose and its corner: ``(k,)``, ``(k, l)``
        (with blocks: the worst block's)."""
        errs, cs = self.worst_blocks(tolerances)
        if errs.shape[1] == 1:
            return errs[:, 0], cs[:, 0]
        b = np.argmax(errs, axis=1)
        rows = np.arange(len(errs))
        return errs[rows, b], cs[rows, b]

    def worst_blocks(self, tolerances: ArrayLike) -> tuple[NDArray, NDArray[np.int8]]:
        """Exact linearised worst error / C of each block at each pose, and its corner:
        ``(k, blocks)``, ``(k, blocks, l)`` (one block without separate bounds)."""
        d = self.check_tolerances(tolerances)
        M = self.normalized
        k, _, l = M.shape
        if self.accuracy.per_axis:
            e = np.abs(M) @ d  # (k, n): Σ_j |m_ij| Δ_j, reached at sign(m_i)
            row = np.argmax(e, axis=1)
            Mi = M[np.arange(k), row]
            corner = np.where(Mi >= 0, 1, -1).astype(np.int8)
            return e[np.arange(k), row][:, None], corner[:, None]
        errs, out = self.worst_rows(d)
        B = self.accuracy.block_count
        return errs.reshape(k, B), out.reshape(k, B, l)

    def check_tolerances(self, tolerances: ArrayLike) -> NDArray[np.float64]:
        """Half-widths as a float vector of the right length, ≥ 0 (a ToleranceBox too)."""
        raw = getattr(tolerances, "tolerances", tolerances)
        d = finite_vector(raw, "tolerances", self.jacobians.shape[2])
        if np.any(d < 0):
            raise InputError(f"tolerances must be >= 0, got {d.tolist()}")
        return d

    def require_mechanism(self, what: str) -> Mechanism:
        """The full model, or a clear refusal naming what needed it."""
        if self.mechanism is None:
            raise InputError(
                f"{what} needs the full model: build the problem from the mechanism "
                "(ToleranceProblem.of(mechanism, C)), not from a sensitivity or an array"
            )
        return self.mechanism

    def __repr__(self) -> str:
        k, n, l = self.shape
        names = ", ".join(self.names[:6]) + (" …" if l > 6 else "")
        return (
            f"ToleranceProblem({k} poses × {n} outputs × {l} variables {names}; "
            f"{self.accuracy.describe()})"
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ToleranceProblem):
            return NotImplemented
        same = all(
            getattr(self, f.name) == getattr(other, f.name)
            for f in fields(self)
            if f.name in ("names", "units", "variations", "outputs", "accuracy")
        )
        return (
            same
            and np.array_equal(self.jacobians, other.jacobians)
            and np.array_equal(self.nominal, other.nominal)
            and np.array_equal(self.poses.values, other.poses.values)
            and self.mechanism is other.mechanism
        )

    __hash__ = None  # type: ignore[assignment]
