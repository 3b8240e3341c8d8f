"""Assignment benchmark: ground grid -> sky formation, N = 1000, 5000, 16000.

Prints one JSON line per (method, N): wall seconds, peak traced memory (tracemalloc, MB),
peak resident set (MB), the objective values and whether the result is proven optimal, plus
``gap_vs_optimum_m2`` (cost minus the proven optimum of the same run, where one finished:
dense baseline or ``exact_sparse``, the proven-optimal ``min_sum_squares(exact=True)``) and
``ratio_vs_dense`` = seconds of the same-run baseline (dense
``scipy.optimize.linear_sum_assignment`` on the full squared-distance matrix, run where it fits
in ``DENSE_BASELINE_MAX`` drones) divided by the method's seconds (> 1: faster than it).

Each run is a separate process with a time limit, so a slow case reports ``"timeout"``
instead of stalling the benchmark. Usage::

    .venv/bin/python bench/assign.py [--sizes 1000 5000 16000] [--timeout 600]
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
METHODS = ("dense_baseline", "min_sum_squares", "exact_sparse", "auction", "bottleneck", "greedy")
DENSE_BASELINE_MAX = 5000


def scenario(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Drones on a shuffled 2 m ground grid; goals random on a 3 m-thick vertical canvas whose
    area is 4 m^2 a drone, 50 m up."""
    rng = np.random.default_rng(seed)
    side = int(np.ceil(np.sqrt(n)))
    k = rng.permutation(n)
    starts = np.column_stack([k % side * 2.0, k // side * 2.0, np.zeros(n)])
    width = 2.0 * side
    goals = np.column_stack([rng.uniform(0, width, n), rng.uniform(-1.5, 1.5, n) + side,
                             rng.uniform(0, width, n) + 50.0])
    return starts, goals


def run_one(method: str, n: int) -> dict:
    from scipy.optimize import linear_sum_assignment
    from scipy.spatial.distance import cdist

    from planner import assignment

    starts, goals = scenario(n)
    tracemalloc.start()
    t0 = time.perf_counter()
    if method == "dense_baseline":
        cost = cdist(starts, goals, "sqeuclidean")
        r, c = linear_sum_assignment(cost)
        seconds = time.perf_counter() - t0
        d = np.sqrt(cost[r, c])
        out = {"cost_sum_squares": float(np.sum(d**2)), "max_distance_m": float(d.max()),
               "exact": True}
    else:
        if method == "exact_sparse":  # the proven-optimal route at any size
            a = assignment.min_sum_squares(starts, goals, exact=True, dense_limit=0)
        else:
            a = assignment.METHODS[method](starts, goals)
        seconds = time.perf_counter() - t0
        out = {"cost_sum_squares": a.cost_sum_squares, "max_distance_m": a.max_distance_m,
               "exact": a.exact, "optimality_gap_m2": a.optimality_gap_m2}
    peak = tracemalloc.get_traced_memory()[1]
    rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return {"bench": "assign", "method": method, "n": n, "seconds": round(seconds, 4),
            "peak_traced_mb": round(peak / 2**20, 1), "peak_rss_mb": round(rss_mb, 1), **out}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 5000, 16000])
    ap.add_argument("--methods", nargs="+", choices=METHODS, default=list(METHODS))
    ap.add_argument("--timeout", type=float, default=600.0, help="seconds per run (600)")
    ap.add_argument("--worker", nargs=2, metavar=("METHOD", "N"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        print(json.dumps(run_one(args.worker[0], int(args.worker[1]))))
        return
    for n in args.sizes:
        baseline = optimum = None
        for method in args.methods:
            if method == "dense_baseline" and n > DENSE_BASELINE_MAX:
                continue
            try:
                done = subprocess.run([sys.executable, __file__, "--worker", method, str(n)],
                                      cwd=ROOT, capture_output=True, text=True,
                                      timeout=args.timeout, check=True)
                row = json.loads(done.stdout.strip().splitlines()[-1])
            except subprocess.TimeoutExpired:
                row = {"bench": "assign", "method": method, "n": n, "seconds": None,
                       "timeout": args.timeout}
            except subprocess.CalledProcessError as exc:
                last = (exc.stderr.strip().splitlines() or ["(no message)"])[-1]
                row = {"bench": "assign", "method": method, "n": n, "seconds": None,
                       "error": last}
            if method in ("dense_baseline", "exact_sparse") and row.get("exact"):
                optimum = row["cost_sum_squares"]
            if method == "dense_baseline":
                baseline = row.get("seconds")
            if baseline and row.get("seconds"):
                row["ratio_vs_dense"] = round(baseline / row["seconds"], 2)
            if optimum is not None and "cost_sum_squares" in row:
                row["gap_vs_optimum_m2"] = round(row["cost_sum_squares"] - optimum, 6)
            print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
