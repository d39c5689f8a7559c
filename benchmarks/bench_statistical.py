"""Benchmark of statistical tolerancing (issue 12, point 6): the gain over the worst case.

Run: ``python benchmarks/bench_statistical.py [--quick] [--json FILE]``.  For PUMA 560 (24
modified-DH tolerances, C = 10 µm, 200 random postures; θ6 capped at 1 mrad as in
bench_synthesis.py) and the 7-joint Panda study (``examples/panda_urdf.toml``: 48 joint-origin
tolerances, 50 µm, 200 postures, its minimum and maximum tolerances), at 1 ppm and 1000 ppm,
normal errors with Δ = 3σ: the exact worst-case table, the statistical table, the geometric
mean of their ratio (the gain), the certified worst-pose rate, the optimality gap and the
time per synthesis.  Then the issue's acceptance check on the Panda at 1000 ppm: a
full-model Monte Carlo (``monte_carlo(..., model="nonlinear", distribution="normal")``)
at the five worst poses of the issued table, one pose at a time, with Clopper–Pearson
intervals; it passes when the worst pose's rate lies in 100 … 1,300 ppm and the gain is
≥ 1.5.  Prints the rows (and writes them as JSON with ``--json``).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from mechtol import ToleranceProblem, synthesize_tolerances
from mechtol.study import load_study
from mechtol.study.statistical import pose_monte_carlo
from mechtol.tolerancing.statistical import ErrorDistribution, statistical_tolerances

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from bench_synthesis import C, puma_mechanism  # noqa: E402  (the same PUMA 560 case)


def puma_case(k: int):
    mech = puma_mechanism(k, np.random.default_rng(0))
    return "PUMA 560 (24 MDH tolerances)", ToleranceProblem.of(mech, C), {"maximum": {
        "theta6": 1e-3}}  # fmt: skip


def panda_case():
    study = load_study(HERE.parent / "examples" / "panda_urdf.toml")
    from mechtol.design.sensitivity import sensitivity

    problem = ToleranceProblem.of(sensitivity(study.mechanism), study.requirement,
                                  mechanism=study.mechanism)  # fmt: skip
    return "Panda (48 URDF origin tolerances)", problem, {"minimum": study.minimum,
                                                         "maximum": study.maximum}  # fmt: skip


def row(name, problem, bounds, target, worst):
    t0 = time.perf_counter()
    table = statistical_tolerances(problem, target, "normal", **bounds)
    elapsed = time.perf_counter() - t0
    return table, {
        "problem": name,
        "poses": problem.shape[0],
        "tolerances": problem.shape[2],
        "target_ppm": target * 1e6,
        "gain_geometric_mean": table.gain_over(worst),
        "worst_rate_ppm": table.rate.worst_rate * 1e6,
        "status": table.status,
        "optimality_gap": table.optimality_gap,
        "time_s": elapsed,
        "iterations": table.iterations,
    }


def acceptance(problem, table, worst, samples: int) -> dict:
    dist = ErrorDistribution("normal", 3.0)
    poses = np.argsort(-table.rate.rates)[:5]
    t0 = time.perf_counter()
    mc = pose_monte_carlo(problem, table.tolerances, dist, poses, samples=samples, rng=1)
    rates = mc.rates
    gain = table.gain_over(worst)
    worst_mc = float(rates.max())
    return {
        "check": "Panda, 1000 ppm, normal, k = 3: full-model Monte Carlo at the 5 worst poses",
        "samples_per_pose": samples,
        "poses": list(mc.poses),
        "linear_certified_ppm": [float(table.rate.rates[i] * 1e6) for i in poses],
        "full_model_ppm": (rates * 1e6).tolist(),
        "clopper_pearson_ppm": [[lo * 1e6, hi * 1e6] for lo, hi in mc.intervals],
        "worst_pose_full_model_ppm": worst_mc * 1e6,
        "gain_geometric_mean": gain,
        "passed": bool(100e-6 <= worst_mc <= 1300e-6 and gain >= 1.5),
        "time_s": time.perf_counter() - t0,
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="1000 ppm only, fewer samples")
    ap.add_argument("--json", help="write the rows to this file")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    targets = (1e-3,) if args.quick else (1e-6, 1e-3)
    rows, out = [], {}
    for name, problem, bounds in (puma_case(200), panda_case()):
        t0 = time.perf_counter()
        worst = synthesize_tolerances(problem, **bounds)
        t_worst = time.perf_counter() - t0
        print(f"{name}: worst-case exact table in {t_worst:.1f} s ({worst.status})", flush=True)
        for target in targets:
            table, r = row(name, problem, bounds, target, worst)
            r["worst_case_time_s"] = t_worst
            rows.append(r)
            print(json.dumps(r), flush=True)
            if name.startswith("Panda") and target == 1e-3:
                out = acceptance(problem, table, worst, 20_000 if args.quick else 200_000)
                print(json.dumps(out), flush=True)
    print(f"({os.cpu_count()} cores; other jobs were running on the machine)")
    if args.json:
        Path(args.json).write_text(json.dumps({"rows": rows, "acceptance": out}, indent=1))


if __name__ == "__main__":
    main()
