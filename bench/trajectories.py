"""Benchmark: planning time and plan quality of every transition method.

Grid (2 m, z = 5 m) -> ring (2 m spacing, z = 8 m), and grid -> shuffled grid with the given
assignment (every drone crossing others), N = 16, 50, 100. Prints one JSON line per method and
case: planning seconds, the ratio to CAPT's time in the same run, the plan's flight time and its
exact minimum separation, or ``refused`` with the method's reason when it cannot keep the
distance the scoring needs (every method keeps it or refuses).

    .venv/bin/python bench/trajectories.py [--sizes 16 50 100]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from planner.collision import pairwise_closest_approach
from planner.trajectories import ground_grid, plan_transition

METHODS = ("capt", "auto", "staged", "astar", "genetic")


def ring(n: int, spacing_m: float, z_m: float) -> np.ndarray:
    """(n,3) points on a horizontal ring with ``spacing_m`` between neighbours."""
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    r = n * spacing_m / (2 * np.pi)
    return np.c_[r * np.cos(a), r * np.sin(a), np.full(n, z_m)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--sizes", type=int, nargs="+", default=[16, 50, 100])
    args = parser.parse_args()
    for n in args.sizes:
        starts = ground_grid(n, 2.0) + [0, 0, 5]
        cases = {"ring": ring(n, 2.0, 8.0),
                 "shuffle": starts[np.random.default_rng(0).permutation(n)]}
        for case, goals in cases.items():
            capt_s = None
            for method in METHODS:
                opts = {"assignment": "given"} if case == "shuffle" else {}
                t0 = time.perf_counter()
                try:
                    plan = plan_transition(method, starts, goals, **opts)
                except ValueError as exc:
                    plan, refused = None, str(exc)
                seconds = time.perf_counter() - t0
                capt_s = capt_s or seconds
                if plan is None:
                    print(json.dumps({"bench": "trajectories", "n": n, "case": case,
                                      "method": method, "seconds": round(seconds, 4),
                                      "refused": refused}), flush=True)
                    continue
                rec = plan.sample(25)
                sep = pairwise_closest_approach(rec.t, rec.pos, 2.0).min_separation_m
                print(json.dumps({
                    "bench": "trajectories", "n": n, "case": case, "method": method,
                    "seconds": round(seconds, 4), "x_capt": round(seconds / capt_s, 1),
                    "duration_s": round(plan.duration_s, 1),
                    "min_separation_m": round(float(sep), 3)}), flush=True)


if __name__ == "__main__":
    main()
