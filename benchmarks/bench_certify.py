"""Benchmarks of ``certify`` (issue 13), kept out of the tests.

Run: ``python benchmarks/bench_certify.py [--quick] [--workers N]``.  Per case: the
certified bound, the worst full-model error found by certify's own samples and by an
independent dense sampling plus local maximisation (``search_worst``), their ratio, the
sub-boxes evaluated and the time (serial chains, and the closed-loop five-bar and PAR2);
then ``synthesize_certified`` on the PUMA 560 (rounds, poses, time).  Prints a Markdown
table (it does not write RESULTS.md).
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from mechtol import ChainMechanism, Poses, synthesize_tolerances
from mechtol.certification import Region, certify, search_worst, synthesize_certified
from mechtol.kinematics.chains import Chain, DHRow
from mechtol.study import load_study

ROOT = Path(__file__).resolve().parents[1]
C = 50e-6


def planar_case():
    chain = Chain.from_dh([DHRow(a=0.5), DHRow(a=0.3)])
    mech = ChainMechanism(chain, {v: v for v in ("a1", "a2", "theta1", "theta2")},
                          Poses([[0.0, 0.0]]), axes="xy")  # fmt: skip
    region = Region.of([[0, 90], [10, 170]], angle_unit="deg")
    return "planar 2R, 4 tolerances, q2 in [10, 170] deg", mech, region, [5e-6, 5e-6, 2e-5, 2e-5]


def puma_case(ranges, label):
    study = load_study(ROOT / "examples" / "puma560_dh.toml")
    region = Region.of(ranges, angle_unit="deg")
    mech = study.mechanism.with_poses(Poses(region.sample(40, 1)))
    box = synthesize_tolerances(mech, C, minimum=study.minimum)  # at 40 sampled postures
    return label, mech, region, box.tolerances


def loop_case(name: str):
    """A closed loop with the exact box synthesised at 40 postures drawn in the region."""
    from mechtol.models import five_bar, par2

    if name == "five-bar":
        mech, ranges = five_bar(np.deg2rad([[120.0, 60.0]])), [[100, 140], [40, 80]]
        label = "five-bar, 5 tolerances, q1 in [100, 140], q2 in [40, 80] deg"
    else:
        # the widest box of the sec. 3 joint ranges (q1 285-360, q2 180-255 deg) on which the
        # loop closes everywhere
        mech, ranges = par2(np.deg2rad([[320.0, 235.0]])), [[285, 360], [215, 255]]
        label = "PAR2, 8 tolerances, q1 in [285, 360], q2 in [215, 255] deg"
    region = Region.of(ranges, angle_unit="deg")
    box = synthesize_tolerances(mech.with_poses(Poses(region.sample(40, 1))), C)
    return label, mech, region, box.tolerances


def cases(quick: bool):
    yield planar_case()
    yield loop_case("five-bar")
    yield loop_case("PAR2")
    yield puma_case([[0, 0], [0, 90], [-90, 0], [-45, 45], [-45, 45], [0, 0]],
                    "PUMA 560, 11 tolerances, q2..q5 varying (90 deg each)")  # fmt: skip
    if not quick:
        yield puma_case([[-160, 160], [-45, 135], [-180, 0], [-90, 90], [-90, 90], [-180, 180]],
                        "PUMA 560, 11 tolerances, all six joints, wide")  # fmt: skip


def row(label, mech, region, d, rtol, executor, starts):
    t = time.perf_counter()
    decision = certify(mech, d, region, C, executor=executor)
    t_decision = time.perf_counter() - t
    t = time.perf_counter()
    tight = certify(mech, d, region, C, rtol=rtol, executor=executor, time_budget=120,
                    max_boxes=2_000_000)  # fmt: skip
    t_tight = time.perf_counter() - t
    t = time.perf_counter()
    found = search_worst(mech, d, region, samples=20_000, starts=starts, rng=0)
    t_search = time.perf_counter() - t
    best = max(found.error, tight.sampled_worst)
    return (f"| {label} | {decision.verdict} ({decision.boxes} boxes, {t_decision:.2f} s) | "
            f"{tight.bound * 1e6:.4f} | {tight.sampled_worst * 1e6:.4f} | "
            f"{found.error * 1e6:.4f} ({t_search:.1f} s) | {tight.bound / best:.4f} | "
            f"{tight.boxes} | {t_tight:.2f} |")  # fmt: skip


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true")
    p.add_argument("--workers", type=int, default=0, help="local processes (0: serial)")
    p.add_argument("--rtol", type=float, default=0.015)
    args = p.parse_args()
    ex = ProcessPoolExecutor(args.workers) if args.workers else None
    print(f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, load "
          f"{os.getloadavg()[0]:.2f}; executor: {args.workers or 'serial'}; C = 50 um; "
          f"tight bound with rtol = {args.rtol}\n")  # fmt: skip
    print("| case | decision | bound (um) | certify's worst sample (um) | search_worst (um) "
          "| bound / best found | boxes | time (s) |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|")
    for label, mech, region, d in cases(args.quick):
        print(row(label, mech, region, np.asarray(d), args.rtol, ex, 4 if args.quick else 8),
              flush=True)  # fmt: skip
    study = load_study(ROOT / "examples" / "puma560_dh.toml")
    region = Region.of([[0, 0], [0, 90], [-90, 0], [-45, 45], [-45, 45], [0, 0]],
                       angle_unit="deg")  # fmt: skip
    t = time.perf_counter()
    table = synthesize_certified(study.mechanism, C, region, samples=40, rng=1,
                                 minimum=study.minimum, executor=ex)  # fmt: skip
    cert = table.certificate
    print(f"\nsynthesize_certified, PUMA 560 q2..q5: {cert.verdict} after {len(table.rounds)} "
          f"rounds, {len(table.poses)} poses, synthesis C = {table.synthesis_bound * 1e6:.4f} "
          f"um, bound {cert.bound * 1e6:.4f} um, {cert.boxes} boxes in the last round, "
          f"{time.perf_counter() - t:.1f} s")  # fmt: skip
    if ex is not None:
        ex.shutdown()


if __name__ == "__main__":
    main()
