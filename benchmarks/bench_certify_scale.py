"""How ``certify`` scales: one fixed workload on an executor (serial, a process pool, or a
Dask ``LocalCluster`` of processes), and how its time grows with the region's dimension.

Run one workload (time it from outside, paired with the serial run)::

    python benchmarks/paired.py -n 3 \\
        --vs "python benchmarks/bench_certify_scale.py --workload kr6-24 --executor serial" \\
        -- python benchmarks/bench_certify_scale.py --workload kr6-24 --executor dask

or the growth with the dimension (2 … 6 free joints, serial, printed as a Markdown table)::

    python benchmarks/bench_certify_scale.py --dimensions

The executors' default workload is the KUKA KR 6 R900 (built in) over the 6-D front work-cell region
of issue 27 (±60°, −120…−30°, −60…30°, ±90°, ±90°, ±180°), its 22 DH parameters toleranced,
the exact box at 200 postures of the region scaled by 0.98 (its worst, 49.70 µm, as close
to C as the table ``synthesize --certify`` issues there), C = 50 µm: a fixed set of
sub-boxes whatever the executor (its chunks are the serial run's), so the ratio of times is
the speed-up.  The Dask cluster's workers run without Dask's statistical profiler (it samples
every thread every 10 ms: docs/certify.md).  The dimensions' is the PUMA 560 of
``examples/puma560_dh.toml`` (11 tolerances, the exact box at 40 postures of each region ×
0.97).

``--workload kr6-24`` is issue 27's own: that robot and region with the base's ``a0,
alpha0`` toleranced too (24 tolerances, six joints vary) and the table ``synthesize
--certify --output`` issued for it (benchmarks/kr6_front_cell_24.toml), C = 50 µm.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from mechtol import Poses, synthesize_tolerances
from mechtol.certification import Region, certify
from mechtol.study import load_study

ROOT = Path(__file__).resolve().parents[1]
C = 50e-6
FOUR = [[0, 0], [0, 90], [-90, 0], [-45, 45], [-45, 45], [0, 0]]
# free joints 2 … 6 (joint 1 is invariant: it turns the error rigidly, so it adds nothing)
GROWTH = [
    [[0, 0], [0, 90], [-90, 0], [0, 0], [0, 0], [0, 0]],
    [[0, 0], [0, 90], [-90, 0], [-45, 45], [0, 0], [0, 0]],
    FOUR,
    [[0, 0], [0, 90], [-90, 0], [-45, 45], [-45, 45], [-90, 90]],
    [[-90, 90], [0, 90], [-90, 0], [-45, 45], [-45, 45], [-90, 90]],
]


FRONT_CELL = [[-60, 60], [-120, -30], [-60, 30], [-90, 90], [-90, 90], [-180, 180]]
KR6 = """
[mechanism]
robot = "kr6r900"
angle_unit = "deg"
[tolerances]
vary = ["theta*", "d*", "a*", "alpha*", "!*0", "!theta7", "!alpha7"]
minimum = { "*" = "1 um", "theta*" = "1 arcsec", "alpha*" = "1 arcsec" }
[poses]
joints = [[0, -90, 0, 0, 0, 0]]
[accuracy]
bound = "50 um"
"""


def workload(ranges, scale: float = 0.97, study=None, postures: int = 40):
    """The mechanism and the table (exact box at ``postures`` postures of the region ×
    ``scale``) of ``study`` (the PUMA 560 by default)."""
    study = study or load_study(ROOT / "examples" / "puma560_dh.toml")
    region = Region.of(ranges, angle_unit="deg")
    mech = study.mechanism.with_poses(Poses(region.sample(postures, 1)))
    box = synthesize_tolerances(mech, C, minimum=study.minimum)
    return study.mechanism, region, np.asarray(box.tolerances) * scale


def kr6_workload(scale: float = 0.98):
    """The KR 6 R900 over the front work cell (see the module's docstring)."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "kr6.toml"
        path.write_text(KR6, encoding="utf-8")
        return workload(FRONT_CELL, scale, load_study(path), postures=200)


def kr6_24_workload():
    """The KR 6 R900 with its base's ``a0, alpha0`` toleranced too (24 tolerances: joint 1 is
    no longer invariant, six joints vary), and the table ``synthesize --certify --output``
    issued for it (benchmarks/kr6_front_cell_24.toml, 2026-12-24: its worst 49.60 µm by an
    independent search)."""
    import tempfile

    from mechtol.study.workflow import read_tolerances

    text = KR6.replace('"!alpha7"]', '"!alpha7", "a0", "alpha0"]')
    text = text.replace("joints = [[0, -90, 0, 0, 0, 0]]", "region = { ranges = "
                        f"{FRONT_CELL}, count = 200, seed = 0 }}")  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "kr6.toml"
        path.write_text(text, encoding="utf-8")
        study = load_study(path)
    table = read_tolerances(study, ROOT / "benchmarks" / "kr6_front_cell_24.toml")
    return study.mechanism, Region.of(FRONT_CELL, angle_unit="deg"), np.asarray(table)


def _executor(kind: str):
    if kind == "serial":
        return None, None
    if kind == "pool":
        from concurrent.futures import ProcessPoolExecutor

        ex = ProcessPoolExecutor(2)
        return ex, ex.shutdown
    import dask
    from distributed import Client, LocalCluster

    # "dask": the profiler off, tune_malloc as --scheduler runs it (dask_executor);
    # "dask-profiled": tune_malloc only; "dask-raw": Dask's defaults
    quiet = {"distributed.worker.profile.enabled": kind != "dask"}
    with dask.config.set(quiet):
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                               dashboard_address=None)  # fmt: skip
    client = Client(cluster)
    if kind != "dask-raw":
        from mechtol.study.workers import tune_malloc

        client.run(tune_malloc)
    return client.get_executor(), lambda: (client.close(), cluster.close())


def one(kind: str, work: str = "kr6") -> None:
    from mechtol.study.workers import tune_malloc

    tune_malloc()  # as the command line does in its own process
    mech, region, d = kr6_workload() if work == "kr6" else kr6_24_workload()
    ex, close = _executor(kind)
    try:
        if ex is not None:  # the workers import mechtol once (seconds): not the scaling
            certify(mech, d, region, C, executor=ex, max_boxes=1)
        t = time.perf_counter()
        c = certify(mech, d, region, C, executor=ex, max_boxes=400_000, time_budget=600)
        print(f"{kind}: {c.verdict}, bound {c.bound * 1e6:.4f} um, {c.boxes} boxes, "
              f"{time.perf_counter() - t:.2f} s in certify")  # fmt: skip
    finally:
        if close is not None:
            close()


def dimensions() -> None:
    print("| free joints | verdict | bound (um) | worst found (um) | covered | boxes | time (s) |")
    print("|---|---|---|---|---|---|---|")
    for ranges in GROWTH:
        mech, region, d = workload(ranges)
        t = time.perf_counter()
        c = certify(mech, d, region, C, time_budget=60)
        free = sum(lo != hi for lo, hi in ranges)
        print(f"| {free} | {c.verdict} | {c.bound * 1e6:.4f} | {c.sampled_worst * 1e6:.4f} | "
              f"{100 * c.covered:.2f} % | {c.boxes:,} | {time.perf_counter() - t:.2f} |",
              flush=True)  # fmt: skip


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    kinds = ("serial", "pool", "dask", "dask-profiled", "dask-raw")
    p.add_argument("--executor", choices=kinds, default="serial")
    p.add_argument("--workload", choices=("kr6", "kr6-24"), default="kr6",
                   help="22 tolerances (joint 1 invariant) or 24 (six joints vary)")
    p.add_argument("--dimensions", action="store_true", help="the growth with the dimension")
    args = p.parse_args()
    dimensions() if args.dimensions else one(args.executor, args.workload)


if __name__ == "__main__":
    main()
