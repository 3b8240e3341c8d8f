"""Benchmark: exact continuous closest approach on a 5-minute show at 25 Hz.

For each N a synthetic but realistic show is generated (ground grid -> takeoff -> four sky
formations with minimum-jerk transitions -> landing, a few deliberate near misses), then:

* ``exact``: :func:`planner.collision.closest_approach` (continuous, exact), with the peak
  memory it allocates (tracemalloc, recording excluded);
* ``kdtree_per_frame``: the usual baseline, ``cKDTree(pos[k]).query_pairs(within)`` on every
  frame (sampled minimum only, so it misses what happens between samples).  For large N it
  is timed on every ``stride``-th frame and scaled up (``frames_timed`` says so);
* ``brute_force`` (N <= 100): every pair on every interval in closed form;
* ``report``: the whole ``build_report`` (metrics, timeline, hotspots) for reference.

Prints one JSON line per measurement and one ``ratio`` line per N; ``seconds`` are CPU seconds
of this process (steadier than wall time on a shared machine; all of it is single-threaded).
Machines are noisy: quote the ratios.  ``--quick``: N = 100, 1000 and a 1-minute show;
``--record``: add N = 16 000.
"""

from __future__ import annotations

import argparse
import json
import time
import tracemalloc

import numpy as np
from scipy.spatial import cKDTree

from planner.collision import closest_approach, segment_closest_approach
from planner.limits import ScoringParams
from planner.recording import DroneState, Recording
from planner.report import build_report

RATE_HZ = 25.0
SPACING_M = 3.0
CRUISE_MPS = 6.0
HOLD_S = 12.0


# ------------------------------------------------------------------------ synthetic show
def _grid_xz(n: int, spacing: float, altitude: float) -> np.ndarray:
    cols = int(np.ceil(np.sqrt(n)))
    k = np.arange(n)
    x, z = (k % cols - (cols - 1) / 2) * spacing, (k // cols) * spacing + altitude
    return np.column_stack([x, np.zeros(n), z])


def _disc_xz(n: int, spacing: float, altitude: float) -> np.ndarray:
    """Vogel sunflower disc: near-uniform spacing."""
    k = np.arange(n) + 0.5
    r = spacing * 0.55 * np.sqrt(k) * np.sqrt(np.pi)
    a = k * np.pi * (3 - np.sqrt(5))
    return np.column_stack([r * np.cos(a), np.zeros(n), r * np.sin(a) + r.max() + altitude])


def _sphere(n: int, spacing: float, altitude: float) -> np.ndarray:
    """Fibonacci sphere, radius chosen for about ``spacing`` between neighbours."""
    radius = spacing * np.sqrt(n / (4 * np.pi)) * 1.05
    k = np.arange(n) + 0.5
    z = 1 - 2 * k / n
    a = k * np.pi * (3 - np.sqrt(5))
    rho = np.sqrt(1 - z * z)
    return radius * np.column_stack([rho * np.cos(a), rho * np.sin(a), z]) + [0, 0,
                                                                               radius + altitude]


def _ground_grid(n: int, spacing: float) -> np.ndarray:
    cols = int(np.ceil(np.sqrt(n)))
    k = np.arange(n)
    return np.column_stack([(k % cols - (cols - 1) / 2) * spacing,
                            (k // cols - (cols - 1) / 2) * spacing, np.zeros(n)])


def _assign(start: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """Goal order for the start order: rank-matched in column strips along x then by z (mostly
    parallel paths, like a cheap show planner; crossings happen at strip borders)."""
    n = start.shape[0]
    strips = int(np.ceil(np.sqrt(n)))

    def order(p: np.ndarray) -> np.ndarray:
        by_x = np.argsort(p[:, 0], kind="stable")
        strip = np.empty(n, dtype=np.intp)
        strip[by_x] = np.arange(n) * strips // n
        return np.lexsort((p[:, 2] + 0.01 * p[:, 1], strip))

    goal_for = np.empty(n, dtype=np.intp)
    goal_for[order(start)] = order(goal)
    return goal[goal_for]


def _near_misses(start: np.ndarray, goal: np.ndarray, rng: np.random.Generator,
                 count: int) -> np.ndarray:
    """Swap the goals of ``count`` neighbouring pairs (their paths cross mid-way) with a
    vertical offset so they pass 0.5-2 m apart instead of colliding."""
    goal = goal.copy()
    _, nn = cKDTree(start).query(start, k=2)
    for a in rng.choice(start.shape[0], size=count, replace=False):
        b = nn[a, 1]
        goal[[a, b]] = goal[[b, a]]
        goal[a, 2] += rng.uniform(1.0, 4.0)  # crossing mid-way: half of it
    return goal


def synthetic_show(n: int, duration_s: float = 300.0, seed: int = 0) -> Recording:
    """A realistic N-drone show of ``duration_s`` at 25 Hz (see the module docstring)."""
    rng = np.random.default_rng(seed)
    ground = _ground_grid(n, SPACING_M)
    sky = [_grid_xz(n, SPACING_M, 20.0), _disc_xz(n, SPACING_M, 20.0),
           _sphere(n, SPACING_M, 20.0), _grid_xz(n, SPACING_M, 25.0) + [0, 10.0, 0]]
    waypoints = [ground, ground + [0, 0, 8.0]]
    for formation in sky + [ground + [0, 0, 8.0], ground]:
        goal = _assign(waypoints[-1], formation)
        if len(waypoints) > 2 and formation is not ground:
            goal = _near_misses(waypoints[-1], goal, rng, max(1, n // 200))
        waypoints.append(goal)
    n_samples = int(round(duration_s * RATE_HZ))
    t = np.arange(n_samples) / RATE_HZ
    pos = np.empty((n_samples, n, 3), dtype=np.float32)
    vel = np.zeros((n_samples, n, 3), dtype=np.float32)
    state = np.full((n_samples, n), DroneState.FLYING, dtype=np.uint8)
    moves = [(a, b, max(4.0, 1.875 * np.linalg.norm(b - a, axis=1).max() / CRUISE_MPS))
             for a, b in zip(waypoints[:-1], waypoints[1:], strict=True)]
    hold = max(1.0, (duration_s - sum(m[2] for m in moves) - 2.0) / len(moves))
    k = int(RATE_HZ)  # one second on the ground first
    pos[:k] = ground
    state[:k] = DroneState.LANDED
    for index, (a, b, move_s) in enumerate(moves):
        steps = min(int(round(move_s * RATE_HZ)), n_samples - k)
        tau = np.arange(1, steps + 1) / (move_s * RATE_HZ)
        s = 10 * tau ** 3 - 15 * tau ** 4 + 6 * tau ** 5
        ds = (30 * tau ** 2 - 60 * tau ** 3 + 30 * tau ** 4) / move_s
        pos[k:k + steps] = a + s[:, None, None] * (b - a)
        vel[k:k + steps] = ds[:, None, None] * (b - a)
        if index == 0:
            state[k:k + steps] = DroneState.TAKING_OFF
        if index == len(moves) - 1:
            state[k:k + steps] = DroneState.LANDING
        k += steps
        rest = min(int(round(hold * RATE_HZ)), n_samples - k)
        pos[k:k + rest] = b
        k += rest
    pos[k:] = waypoints[-1]
    state[k:] = DroneState.LANDED
    return Recording(t=t, pos=pos, vel=vel, led=np.zeros((1, n, 3), np.uint8).repeat(
        n_samples, 0), state=state, targets=waypoints[-1], meta={"sample_rate_hz": RATE_HZ})


# ----------------------------------------------------------------------------- baselines
def kdtree_per_frame(pos: np.ndarray, within_m: float, stride: int = 1) -> tuple[float, int]:
    """Sampled minimum over pairs within ``within_m`` on frames 0, stride, 2*stride, ...;
    returns (minimum, pairs found)."""
    best, found = np.inf, 0
    for k in range(0, pos.shape[0], stride):
        p = pos[k]
        pairs = cKDTree(p).query_pairs(within_m, output_type="ndarray")
        found += len(pairs)
        if len(pairs):
            d = np.linalg.norm(p[pairs[:, 0]] - p[pairs[:, 1]], axis=1)
            best = min(best, float(d.min()))
    return best, found


def brute_force(pos: np.ndarray, within_m: float) -> tuple[float, int, int]:
    """Every pair on every interval in closed form: (global minimum, pairs within, examined)."""
    p = pos.astype(np.float64)
    best, within, n = np.inf, 0, p.shape[1]
    for i in range(n - 1):
        d, _ = segment_closest_approach(p[:-1, i:i + 1], p[1:, i:i + 1], p[:-1, i + 1:],
                                        p[1:, i + 1:])
        d_pair = d.min(axis=0)
        best = min(best, float(d_pair.min()))
        within += int(np.count_nonzero(d_pair < within_m))
    return best, within, (p.shape[0] - 1) * n * (n - 1) // 2


# ------------------------------------------------------------------------------- running
def _timed(fn, *args):
    """(result, CPU seconds of this process): steadier than wall time on a shared machine
    (everything measured here is single-threaded)."""
    start = time.process_time()
    out = fn(*args)
    return out, time.process_time() - start


def _peak_mib(fn, *args) -> float:
    tracemalloc.start()
    fn(*args)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak / 2 ** 20


def bench(n: int, duration_s: float, params: ScoringParams, with_report: bool) -> None:
    within = params.warning_distance_m
    rec = synthetic_show(n, duration_s)
    emit = lambda **row: print(json.dumps({"n": n, "samples": rec.n_samples, **row}),  # noqa: E731
                               flush=True)
    exact, exact_s = _timed(closest_approach, rec, within)
    emit(method="exact", seconds=round(exact_s, 4), pairs_examined=exact.pairs_examined,
         pairs_within=len(exact), min_separation_m=exact.min_separation_m,
         peak_mib=round(_peak_mib(closest_approach, rec, within), 1),
         recording_mib=round(rec.pos.nbytes / 2 ** 20, 1))
    stride = max(1, n // 500)
    (kd_min, kd_found), kd_s = _timed(kdtree_per_frame, rec.pos, within, stride)
    kd_s *= stride
    emit(method="kdtree_per_frame", seconds=round(kd_s, 4), frames_timed=len(
        range(0, rec.n_samples, stride)), pairs_found=kd_found, sampled_min_m=kd_min)
    ratio = {"method": "ratio", "speedup_vs_kdtree_per_frame": round(kd_s / exact_s, 2),
             "exact_below_sampled_m": round(kd_min - exact.min_separation_m, 4)}
    if n <= 100:
        (bf_min, bf_within, bf_examined), bf_s = _timed(brute_force, rec.pos, within)
        emit(method="brute_force", seconds=round(bf_s, 4), pairs_examined=bf_examined,
             pairs_within=bf_within, min_separation_m=bf_min)
        ratio.update(speedup_vs_brute_force=round(bf_s / exact_s, 2),
                     equals_brute_force=bool(abs(bf_min - exact.min_separation_m) < 1e-9
                                             and bf_within == len(exact)))
    if with_report:
        _, report_s = _timed(build_report, rec, params)
        emit(method="report", seconds=round(report_s, 4))
    emit(**ratio)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="N = 100 and 1000, 1-minute show")
    parser.add_argument("--record", action="store_true", help="also N = 16 000")
    parser.add_argument("--drones", type=int, nargs="*", help="explicit list of N")
    parser.add_argument("--no-report", action="store_true", help="skip the build_report timing")
    args = parser.parse_args(argv)
    sizes = args.drones or ([100, 1000] if args.quick else [100, 1000, 5000])
    if args.record:
        sizes.append(16000)
    duration = 60.0 if args.quick else 300.0
    for n in sizes:
        bench(n, duration, ScoringParams(), not args.no_report)


if __name__ == "__main__":
    main()
