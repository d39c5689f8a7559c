"""Benchmark: exact synthesis against the paper heuristic (Caro-TB), kept out of the tests.

Run: ``python benchmarks/bench_synthesis.py [--quick]``.  Prints a table and writes
``benchmarks/RESULTS.md``.  For every problem: box volume (log10 of Π 2Δ), worst
linearised error / C over all poses (exact oracle; > 1 means rejects), worst full-model
error / C, and time.  Ratios are measured in the same run on the same machine.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import numpy as np

from mechtol import (
    ChainMechanism,
    MDHRow,
    MechtolError,
    Poses,
    SerialChain,
    synthesize_tolerances,
    validate_box,
)
from mechtol.models import orthogonal_3r_chain, planar_2r_chain

C = 10e-6


def puma560() -> SerialChain:
    """PUMA 560 in modified DH (Craig, Introduction to Robotics, 3rd ed., table 3.4), SI units,
    with a 0.1 m tool along z6."""
    h = np.pi / 2
    return SerialChain(
        (
            MDHRow("1"),
            MDHRow("2", alpha=-h),
            MDHRow("3", d=0.4318, r=0.15005),
            MDHRow("4", alpha=-h, d=0.0203, r=0.4318),
            MDHRow("5", alpha=h),
            MDHRow("6", alpha=-h),
            MDHRow("E", r=0.1, kind="fixed"),
        ),
        name="PUMA 560",
    )


def problems(k: int, rng: np.random.Generator):
    q2 = rng.uniform(-np.pi, np.pi, (k, 2))
    yield (
        "2R (l1, l2)",
        ChainMechanism(planar_2r_chain(5.61, 3.97), {"l1": "d2", "l2": "dE"}, Poses(q2), axes="xy"),
    )
    q3 = rng.uniform(-np.pi, np.pi, (k, 3))
    yield (
        "3R (d2, r2, d3)",
        ChainMechanism(
            orthogonal_3r_chain(1.75, 2.5, 3.25, 2.5),
            {"d2": "d2", "r2": "r2", "d3": "d3"},
            Poses(q3),
        ),
    )
    chain = puma560()
    names = [f"{g}{j}" for j in range(1, 7) for g in ("alpha", "d", "theta", "r")]
    q6 = rng.uniform(-np.pi, np.pi, (k, 6))
    yield "PUMA 560 (24 MDH parameters)", ChainMechanism(chain, {n: n for n in names}, Poses(q6))


def run(method: str, mech) -> dict:
    t0 = time.perf_counter()
    # θ6 turns the tool about its own axis: no effect on the position, so it needs a cap
    cap = {"maximum": {"theta6": 1e-3}} if "theta6" in mech.variables_map else {}
    try:
        box = synthesize_tolerances(mech, C, method=method, **cap)
    except MechtolError as exc:
        return {"method": method, "error": str(exc).split(";")[0]}
    elapsed = time.perf_counter() - t0
    v = validate_box(mech, box, C)
    return {
        "method": method,
        "time": elapsed,
        "log10_volume": float(np.sum(np.log10(2 * box.tolerances))),
        "linear": v.linear.worst,
        "nonlinear": v.worst_nonlinear,
        "rounds": box.iterations,
        "constraints": box.constraints,
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="100 poses only")
    args = ap.parse_args()
    rng = np.random.default_rng(2026)
    rows = []
    for k in (100,) if args.quick else (100, 1000):
        for name, mech in problems(k, rng):
            for method in ("exact", "caro", "caro-modified"):
                r = run(method, mech)
                r.update(problem=name, poses=k)
                rows.append(r)
                print(_line(r), flush=True)
    _write(rows)


def _line(r: dict) -> str:
    if "error" in r:
        return f"{r['problem']:30s} {r['poses']:6d} {r['method']:14s} failed: {r['error']}"
    return (
        f"{r['problem']:30s} {r['poses']:6d} {r['method']:14s} {r['time']:8.2f} s  "
        f"log10 vol {r['log10_volume']:9.3f}  lin/C {r['linear']:.4f}  "
        f"nonlin/C {r['nonlinear']:.4f}"
    )


def _write(rows: list[dict]) -> None:
    lines = [
        "# Synthesis benchmark",
        "",
        f"Machine: {platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}; C = 10 µm; poses drawn uniformly in joint space "
        "(seed 2026).",
        "",
        "| problem | poses | method | time (s) | log10 volume | worst linear / C | "
        "worst non-linear / C | rounds | constraints |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if "error" in r:
            lines.append(
                f"| {r['problem']} | {r['poses']} | {r['method']} | failed: {r['error']} "
                "| | | | | |"
            )
            continue
        lines.append(
            f"| {r['problem']} | {r['poses']} | {r['method']} | {r['time']:.2f} | "
            f"{r['log10_volume']:.3f} | {r['linear']:.4f} | {r['nonlinear']:.4f} | "
            f"{r['rounds']} | {r['constraints']} |"
        )
    lines += [
        "",
        "A worst error / C above 1 means the box has rejects at some pose: the paper "
        "heuristics check only the most restrictive ellipsoid and the sign(V) corner.",
        "",
    ]
    Path(__file__).with_name("RESULTS.md").write_text("\n".join(lines))


if __name__ == "__main__":
    main()
