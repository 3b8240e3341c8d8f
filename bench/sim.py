"""Benchmark: real-time factor of the whole simulator (physics, TDMA link, recording).

For each size the workload is what a show does: every drone takes off to 10 m, flies out to a
grid 1.5 times its start grid at 12 m (4 m/s, less where an axis limit would be exceeded), and
hovers; every command must be accepted and flown (a refused or failed one stops the benchmark
with an error rather than printing a figure for less flight); the TDMA link (default 1 ms
slots, so a frame lasts (N + 1) ms) carries every command and telemetry report, and the
recorder samples at 25 Hz. The real-time factor is simulated seconds per wall-clock second.

Each engine line also splits the wall time between the physics (``fleet.step``), the setpoint
sampling, the collision check, the link, the recorder and the rest of the engine, so the cost
of the engine's own machinery is visible beside the physics.

In the same run the per-drone Python-loop model of ``bench/loop_baseline.py`` is timed against
the vectorized ``DynamicFleet`` at N = 10 and 100 (hovering, physics step only), with the
ratio. With ``--obstacles K`` the 1000-drone sizes run again with K towers (cylinders 1 m in
radius, 30 m tall) evenly on a circle 5 m beyond the corners of the target grid, so the swept
drone-obstacle test runs every step for every drone × obstacle, and a ``sim_obstacles`` line
gives the real-time factors without and with them and their ratio. Prints JSON lines. Each
size runs three times on fresh engines and reports the fastest run (the first run of a process
also loads the compiled kernels); ``--quick`` runs short shows once each (under a minute in
all, two more with ``--obstacles``).

    .venv/bin/python bench/sim.py [--quick] [--obstacles K]
"""

from __future__ import annotations

import argparse
import functools
import json
import time
from collections.abc import Callable

import numpy as np
from loop_baseline import LoopFleet  # bench/loop_baseline.py, beside this script

from client_api.protocol import CommandStatus, Goto, Phase, Takeoff
from planner.limits import Geofence
from planner.obstacles import Cylinder
from planner.profiles import axis_limited_speed
from server.sim.config import EngineConfig
from server.sim.engine import Engine
from server.sim.vehicles import DynamicFleet

#: (fidelity, drones, goal real-time factor or None)
SIZES = [("dynamic", 1, None), ("dynamic", 10, None), ("dynamic", 100, None),
         ("dynamic", 1000, 20.0), ("kinematic", 1000, None), ("kinematic", 10_000, 50.0),
         ("kinematic", 16_000, 1.0)]
#: seconds of show to simulate after the commands are submitted: (quick, full); long enough
#: for the takeoff and the goto to go out over a 16 s frame in the full run
SHOW_S = {"quick": 6.0, "full": 40.0}
TAKEOFF_ALTITUDE_M = 10.0
GRID_ALTITUDE_M = 12.0
#: path speed of the fly-out, m/s, capped per drone so that no axis limit is exceeded (the
#: 2 m climb of a drone near the centre would otherwise ask for more than 3 m/s up)
CRUISE_MPS = 4.0
#: the size ``--obstacles`` runs again with obstacles
OBSTACLE_SIZE = 1000
WIDE_FENCE = Geofence(min_xyz=(-1000.0, -1000.0, 0.0), max_xyz=(1000.0, 1000.0, 120.0))


def _timed(totals: dict[str, float], name: str, fn: Callable) -> Callable:
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        start = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            totals[name] += time.perf_counter() - start
    return wrapper


def _instrument(engine: Engine) -> dict[str, float]:
    """Wrap the engine's parts in timers (instance attributes shadow the methods)."""
    totals = dict.fromkeys(("physics", "setpoints", "collisions", "obstacles", "link",
                            "recorder"), 0.0)
    engine.fleet.step = _timed(totals, "physics", engine.fleet.step)
    engine.tracks.sample = _timed(totals, "setpoints", engine.tracks.sample)
    engine.collider.check = _timed(totals, "collisions", engine.collider.check)
    engine.obstacles.check = _timed(totals, "obstacles", engine.obstacles.check)
    engine.link.exchange = _timed(totals, "link", engine.link.exchange)
    engine._sample = _timed(totals, "recorder", engine._sample)
    return totals


def engine_run(fidelity: str, n: int, show_s: float, goal: float | None,
               repeats: int = 1, obstacles: int = 0) -> dict:
    """The workload ``repeats`` times, each on a fresh engine with ``obstacles`` towers; the
    line of the fastest run (timeit's convention: the least disturbed one; every run's wall
    time is in ``walls_s``)."""
    runs = [_engine_run_once(fidelity, n, show_s, obstacles) for _ in range(repeats)]
    line = min(runs, key=lambda r: r["wall_s"])
    line["walls_s"] = [r["wall_s"] for r in runs]
    if goal is not None:
        line.update(goal_realtime_factor=goal, meets_goal=line["realtime_factor"] >= goal)
    return line


def _refused(status: CommandStatus, command: Goto | Takeoff) -> SystemExit:
    return SystemExit(f"bench/sim.py: drone {command.drone}'s {type(command).__name__} failed "
                      f"({status.error.code}: {status.error.message}); a benchmark whose "
                      "commands are not all flown measures less than its workload says")


def _submit_accepted(engine: Engine, command: Goto | Takeoff) -> int:
    """Submit ``command`` and return its seq; a refused one stops the benchmark."""
    status = engine.submit(command)
    if status.phase is Phase.FAILED:
        raise _refused(status, command)
    return status.seq


def _check_all_flown(engine: Engine, submitted: dict[int, Goto | Takeoff]) -> None:
    """Every submitted command delivered and not failed by the end of the run."""
    for seq, command in submitted.items():
        status = engine.status(seq)
        if status.phase is Phase.FAILED:
            raise _refused(status, command)


def towers_around(n: int, k: int) -> tuple[Cylinder, ...]:
    """``k`` towers evenly on a circle 5 m beyond the corners of ``n`` drones' target grid
    (1.5 times the home grid), clear of every drone's flight."""
    half = 1.5 * EngineConfig(n_drones=n).home_positions()[:, :2].max(initial=0.0)
    ring_m = float(np.hypot(half, half)) + 5.0
    angles = 2.0 * np.pi * np.arange(k) / max(k, 1)
    return tuple(Cylinder(name=f"tower-{i}", centre_m=(ring_m * np.cos(a), ring_m * np.sin(a)),
                          radius_m=1.0, height_m=30.0) for i, a in enumerate(angles))


def _engine_run_once(fidelity: str, n: int, show_s: float, obstacles: int = 0) -> dict:
    config = EngineConfig(n_drones=n, seed=1, fidelity=fidelity, geofence=WIDE_FENCE,
                          time_limit_s=10 * show_s, obstacles=towers_around(n, obstacles))
    engine = Engine(config)
    home = engine.home_positions
    hover = home + [0.0, 0.0, TAKEOFF_ALTITUDE_M]
    target = 1.5 * home + [0.0, 0.0, GRID_ALTITUDE_M]
    move = target - hover
    speed = axis_limited_speed(move / np.linalg.norm(move, axis=1, keepdims=True), CRUISE_MPS,
                               config.limits)
    commands = [Takeoff(drone=i, altitude_m=TAKEOFF_ALTITUDE_M) for i in range(n)]
    commands += [Goto(drone=i, x_m=x, y_m=y, z_m=z, speed_mps=v)
                 for i, ((x, y, z), v) in enumerate(zip(target.tolist(), speed.tolist(),
                                                        strict=True))]
    submitted = {_submit_accepted(engine, command): command for command in commands}
    totals = _instrument(engine)
    start = time.perf_counter()
    engine.advance(show_s)
    wall = time.perf_counter() - start
    _check_all_flown(engine, submitted)
    parts = {k: round(v / wall, 3) for k, v in totals.items()}
    parts["engine_rest"] = round(1.0 - sum(parts.values()), 3)
    flying = int(np.count_nonzero(engine.fleet.pos[:, 2] > 5.0))
    arrived = int(np.count_nonzero(np.linalg.norm(engine.fleet.pos - target, axis=1) < 0.1))
    if engine.fleet.crashed.any():
        raise SystemExit(f"bench/sim.py: {int(engine.fleet.crashed.sum())} drones crashed; the "
                         "benchmark's workload must fly without a collision")
    return {"bench": "sim", "fidelity": fidelity, "n_drones": n, "obstacles": obstacles,
            "sim_s": show_s,
            "wall_s": round(wall, 3), "realtime_factor": round(show_s / wall, 2),
            "physics_rate_hz": 1.0 / engine.dt_s, "frame_s": engine.link.frame_s,
            "drones_airborne_at_end": flying,
            "drones_at_target_at_end": arrived, "wall_share": parts,
            "engine_overhead_share": round(1.0 - parts["physics"] - parts["setpoints"], 3)}


def obstacle_ratio(plain: dict, with_k: dict) -> dict:
    """The real-time factors of one size without and with obstacles, and their ratio."""
    return {"bench": "sim_obstacles", "fidelity": plain["fidelity"],
            "n_drones": plain["n_drones"], "obstacles": with_k["obstacles"],
            "realtime_factor_without": plain["realtime_factor"],
            "realtime_factor_with": with_k["realtime_factor"],
            "slowdown_with_over_without": round(plain["realtime_factor"]
                                                / with_k["realtime_factor"], 3),
            "obstacles_wall_share": with_k["wall_share"]["obstacles"]}


def loop_baseline_runs(steps: int) -> list[dict]:
    """The per-drone Python loop against DynamicFleet, physics step only, hovering at 2 m."""
    lines = []
    dt = 1.0 / 200.0
    for n in (10, 100):
        fleets = {"vectorized": DynamicFleet(n), "loop": LoopFleet(n)}
        walls = {}
        for name, fleet in fleets.items():
            start_pos = np.zeros((n, 3))
            start_pos[:, 0] = 2.0 * np.arange(n)
            fleet.place(np.arange(n), start_pos)
            sp = start_pos + [0.0, 0.0, 2.0]
            zeros, armed = np.zeros((n, 3)), np.ones(n, dtype=bool)
            t0 = time.perf_counter()
            for _ in range(steps):
                fleet.step(dt, sp, zeros, zeros, armed)
            walls[name] = time.perf_counter() - t0
        sim_s = steps * dt
        lines.append({"bench": "loop_baseline", "fidelity": "dynamic", "n_drones": n,
                      "sim_s": sim_s,
                      "realtime_factor_vectorized": round(sim_s / walls["vectorized"], 2),
                      "realtime_factor_loop": round(sim_s / walls["loop"], 2),
                      "ratio_vectorized_over_loop": round(walls["loop"] / walls["vectorized"],
                                                          1)})
    return lines


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="short shows, under a minute")
    parser.add_argument("--obstacles", type=int, default=0, metavar="K",
                        help="also run the 1000-drone sizes with K towers and print the ratio")
    args = parser.parse_args(argv)
    if args.obstacles < 0:
        parser.error(f"--obstacles needs a count >= 0, got {args.obstacles}")
    show_s = SHOW_S["quick" if args.quick else "full"]
    repeats = 1 if args.quick else 3
    for fidelity, n, goal in SIZES:
        plain = engine_run(fidelity, n, show_s, goal, repeats)
        print(json.dumps(plain), flush=True)
        if args.obstacles and n == OBSTACLE_SIZE:
            with_k = engine_run(fidelity, n, show_s, None, repeats, args.obstacles)
            print(json.dumps(with_k), flush=True)
            print(json.dumps(obstacle_ratio(plain, with_k)), flush=True)
    for line in loop_baseline_runs(steps=200 if args.quick else 1000):
        print(json.dumps(line), flush=True)


if __name__ == "__main__":
    main()
