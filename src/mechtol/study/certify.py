"""A study's tolerance table certified over a region of poses (``mechtol certify``), and the
synthesis that certifies (``synthesize --certify``): study-level glue over
:mod:`mechtol.certification`, in the study's units at the edges."""

from __future__ import annotations

from concurrent.futures import Executor
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Unpack

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..certification import Certificate, CertifiedTable, Region, certify, synthesize_certified
from ..certification.loop import RoundKeywords
from ..certification.search import search_seeds
from ..errors import InputError
from .spec import locate
from .study import Study

__all__ = ["StudyCertificate", "StudyCertifiedSynthesis", "certify_study", "study_region",
           "synthesize_certified_study"]  # fmt: skip


def study_region(study: Study, ranges: ArrayLike | None = None) -> Region:
    """The region ``[[lo, hi], …]`` of a study (one row per joint, revolute joints in the
    study's ``angle_unit``, prismatic ones in m; ``lo = hi`` fixes a joint), in SI.

    Parameters
    ----------
    study : Study
        The study (its chain and angle unit).
    ranges : array_like, shape (dof, 2), optional
        The ranges; by default those of the study file's ``[poses] region = { ranges = … }``
        (``study.spec.poses.region``, a mapping or an object with ``ranges``).

    Examples
    --------
    >>> from types import SimpleNamespace as NS
    >>> from mechtol import robot
    >>> study = NS(chain=robot("planar2r"), spec=NS(mechanism=NS(angle_unit="deg")))
    >>> study_region(study, [[0, 90], [45, 45]]).hi.round(4).tolist()
    [1.5708, 0.7854]
    """
    if ranges is None:
        spec = getattr(getattr(study.spec, "poses", None), "region", None)
        ranges = spec.get("ranges") if isinstance(spec, dict) else getattr(spec, "ranges", None)
        if ranges is None:
            raise InputError(f"{study.path}: the study has no [poses] region; give "
                             "region = { ranges = [[lo, hi], …] } (one per joint)")  # fmt: skip
    unit = study.spec.mechanism.angle_unit
    return Region.of(ranges, angle_unit=unit, joint_types=study.chain.joint_types)


def pose_in_study_units(study: Study, q: NDArray) -> list[float]:
    """Joint values in the study's angle unit (m for prismatic joints); never -0."""
    k = 180 / np.pi if study.spec.mechanism.angle_unit == "deg" else 1.0
    rev = np.array([t == "revolute" for t in study.chain.joint_types])
    return (np.where(rev, q * k, q) + 0.0).tolist()


def pose_text(study: Study, q: NDArray) -> str:
    """``(0, 45, 0.1 m, …) deg``: each joint in its unit (the angle unit, m when prismatic)."""
    unit = study.spec.mechanism.angle_unit
    vals = pose_in_study_units(study, q)
    cells = [f"{v:.4g}" + (" m" if t == "prismatic" else "")
             for v, t in zip(vals, study.chain.joint_types)]  # fmt: skip
    return f"({', '.join(cells)}) {unit}" if "revolute" in study.chain.joint_types else (
        f"({', '.join(cells)})")  # fmt: skip


def _certificate_dict(study: Study, c: Certificate) -> dict[str, object]:
    doc = c.to_dict()
    if doc["counterexample"] is not None:
        doc["counterexample"]["pose"] = pose_in_study_units(study, c.pose)
    lo, hi = pose_in_study_units(study, c.region.lo), pose_in_study_units(study, c.region.hi)
    doc.update({"requirement_m": c.requirement, "angle_unit": study.spec.mechanism.angle_unit,
                "region": [list(r) for r in zip(lo, hi)]})  # fmt: skip
    return doc


@dataclass(frozen=True, repr=False)
class StudyCertificate:
    """A study's table and its certificate over a region."""

    study: Study
    certificate: Certificate

    @property
    def certified(self) -> bool:
        """The table holds over the whole region."""
        return self.certificate.certified

    def __repr__(self) -> str:
        return f"StudyCertificate({self.study.name!r}: {self.certificate!r})"

    def to_dict(self) -> dict[str, object]:
        """``{"study", "verdict", "bound_m", "sampled_worst_m", "counterexample": {"pose",
        "corner", "error_m"} | null, "boxes", "time_s", "requirement_m", "angle_unit",
        "region"}``; poses and the region in the study's ``angle_unit`` (m for prismatic)."""
        return {"study": self.study.name, **_certificate_dict(self.study, self.certificate)}


def certify_study(
    study: Study,
    tolerances: ArrayLike,
    region: Region,
    *,
    rtol: float | None = None,
    max_boxes: int = 200_000,
    time_budget: float = 120.0,
    executor: Executor | None = None,
    progress=None,
) -> StudyCertificate:
    """Certify a tolerance table (SI, the study's variable order; or an ``IssuedTable``) over
    ``region`` (see :func:`study_region`) for the study's requirement, with the full model
    (a serial chain's seeded with the worst a search finds, ``search_seeds``);
    a calibrated study's with the linear model of its calibration (the robot of the worst
    found calibrated with the full model: :class:`~mechtol.certification.Certificate`)."""
    _enclosable(study)
    tol = np.asarray(getattr(tolerances, "tolerances", tolerances), dtype=float)
    source = study.mechanism
    if study.calibration is not None:
        from .workflow import with_noise

        source = study.problem
        if len(tol) == len(study.variables):  # the drawing's table: the noise is declared
            tol = with_noise(study, tol)
    seeds = None if study.calibration is not None else search_seeds(source, tol, region)
    with _study_poses(study):
        c = certify(source, tol, region, study.requirement, rtol=rtol, seeds=seeds,
                    max_boxes=max_boxes, time_budget=time_budget, executor=executor,
                    progress=progress)  # fmt: skip
    return StudyCertificate(study, c)


def _enclosable(study: Study) -> None:
    """Refuse, at the study's line, a calibrated parallel robot (certify bounds calibrated
    serial robots only)."""
    closure = getattr(study.mechanism, "closure", None)
    if closure is not None and study.calibration is not None:
        where = locate(study.spec_text, study.path, "calibration")
        raise InputError(f"{where}: [calibration]: certify bounds a calibrated serial robot "
                         f"only; validate the {study.spec.mechanism.parallel}'s table after "
                         "calibration at its poses (mechtol validate: the full model and Monte "
                         "Carlo), or certify it without [calibration]")  # fmt: skip


@contextmanager
def _study_poses(study: Study):
    """A loop certification's refusal at a pose, restated at the region's line with the pose
    in the study's units."""
    from ..certification.closed import PoseRefusal

    try:
        yield
    except PoseRefusal as exc:
        key = "region" if getattr(study.spec.poses, "region", None) is not None else "sample"
        where = locate(study.spec_text, study.path, "poses", key)
        raise InputError(f"{where}: poses.{key}: {exc.name}: {exc.head} at "
                         f"{pose_text(study, exc.pose)}{exc.tail}") from None


@dataclass(frozen=True, repr=False)
class StudyCertifiedSynthesis:
    """The issued table of a study, synthesised until certified over a region.

    ``issued`` is the rounded table (:func:`~mechtol.study.workflow.issue`) that ``table``'s
    certificate covers.
    """

    study: Study
    table: CertifiedTable

    @property
    def issued(self):
        """The issued (rounded) table of the last round."""
        return self.table.issued

    @property
    def certified(self) -> bool:
        """The issued table holds over the whole region."""
        return self.table.certified

    def __repr__(self) -> str:
        return f"StudyCertifiedSynthesis({self.study.name!r}: {self.table!r})"

    def to_dict(self) -> dict[str, object]:
        """The issued table, its certificate, the rounds and the synthesis bound."""
        t = self.table
        return {"study": self.study.name, "issued": self.issued.to_dict(),
                "certificate": _certificate_dict(self.study, t.certificate),
                "rounds": len(t.rounds), "poses": len(t.poses),
                "synthesis_bound_m": t.synthesis_bound}  # fmt: skip


def synthesize_certified_study(
    study: Study,
    region: Region,
    *,
    poses: ArrayLike | None = None,
    **rounds: Unpack[RoundKeywords],
) -> StudyCertifiedSynthesis:
    """The study's exact table, issued (rounded onto its steps), certified over ``region``:
    synthesise on ``poses`` (SI; by default ``samples`` poses drawn in the region), certify
    the issued table, add the poses above C, repeat
    (:func:`~mechtol.certification.synthesize_certified`, whose ``samples``, ``rng``,
    ``max_rounds``, ``max_boxes``, ``time_budget`` and ``executor`` ``rounds`` gives).  The
    study's minimum, maximum, groups, fixed tolerances and cost apply; the method is the
    exact one."""
    from ..tolerancing.full_model import FullModelExcess
    from .messages import study_terms
    from .workflow import _absorbed_excess, issue

    _enclosable(study)
    with study_terms(study), _study_poses(study):
        try:
            t = synthesize_certified(
                study.mechanism, study.requirement, region, poses=poses,
                constraints=study.constraints,
                issue=lambda problem, tol: issue(study, problem, tol),
                calibration=study.calibration, **rounds,
            )  # fmt: skip
        except FullModelExcess as exc:  # a calibrated robot's excess: the maxima, in its terms
            raise _absorbed_excess(study, study.problem, exc.worst) from None
    return StudyCertifiedSynthesis(study, t)
