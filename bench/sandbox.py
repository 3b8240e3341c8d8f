"""Benchmark: what the grader's sandbox costs a run, against the same script unsandboxed.

Three workloads, each script run through ``server.runner.run_sandboxed`` in ``bubblewrap``
mode and in ``none`` mode (the same host, pipe and interpreter, but no prlimit, no bwrap and
no account switch), interleaved so both meet the same machine load:

* ``startup``: one drone, ``connect(0)`` only: the fixed cost of a run (start-up to the
  script's first request, and the whole run);
* ``grid_to_ring``: ``examples/grid_to_ring.py`` with 16 drones (dynamic fidelity), the size of
  a course assignment; also flown embedded (in this process, no pipe) for reference;
* ``round_trip``: 2000 ``get_telemetry()`` calls timed inside the script: the pipe's cost per
  call, next to the same calls on the embedded simulator.

Prints JSON lines: one per workload and mode (median of ``--repeats`` runs, wall seconds) and
one ``ratio`` line per workload with the sandbox's overhead in seconds and as a ratio to the
unsandboxed baseline. Goal: overhead under 0.3 s a run.

    .venv/bin/python bench/sandbox.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

from client_api.show import Show
from server.runner.inprocess import fly_script
from server.runner.run import run_sandboxed
from server.runner.sandbox import Limits
from server.sim.config import EngineConfig

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
CALLS = 2000
STARTUP = "from client_api import connect\nconnect(0)\n"
ROUND_TRIP = f"""
import time
from client_api import connect
d = connect(0)
t0 = time.perf_counter()
for _ in range({CALLS}):
    d.get_telemetry()
print((time.perf_counter() - t0) / {CALLS} * 1e6)
"""
MODES = ("bubblewrap", "none")


def _sandboxed(script: str, config: EngineConfig, mode: str) -> dict:
    result = run_sandboxed(script, config, Limits(wall_s=120.0, cpu_s=120), mode=mode)
    if result.outcome != "ok":
        raise SystemExit(f"bench/sandbox.py: the {mode} run failed: {result.message}\n"
                         f"{result.stderr}")
    line = {**result.timings, "requests": result.requests}
    if script is ROUND_TRIP:
        line["us_per_call"] = float(result.stdout)
    return line


def _embedded(path: Path, config: EngineConfig) -> dict:
    t0 = time.perf_counter()
    outcome = fly_script(path, Show.from_config(config), spin_warning_s=None).outcome
    if not outcome.ok:
        raise SystemExit(f"bench/sandbox.py: the embedded run failed: {outcome.message}")
    return {"total_s": time.perf_counter() - t0}


def _embedded_round_trip(config: EngineConfig) -> dict:
    drone = Show.from_config(config).connect(0)
    t0 = time.perf_counter()
    for _ in range(CALLS):
        drone.get_telemetry()
    return {"us_per_call": (time.perf_counter() - t0) / CALLS * 1e6}


def _median(runs: list[dict]) -> dict:
    return {key: round(statistics.median(r[key] for r in runs), 4) for key in runs[0]}


def workload(name: str, script: str, config: EngineConfig, repeats: int) -> list[dict]:
    runs: dict[str, list[dict]] = {mode: [] for mode in MODES}
    for _ in range(repeats):
        for mode in MODES:
            runs[mode].append(_sandboxed(script, config, mode))
    lines = [{"bench": "sandbox", "workload": name, "mode": mode, "n_drones": config.n_drones,
              "repeats": repeats, **_median(r)} for mode, r in runs.items()]
    boxed, plain = lines[0], lines[1]
    ratio = {"bench": "sandbox", "workload": name, "ratio": "bubblewrap/none",
             "overhead_s": round(boxed["total_s"] - plain["total_s"], 4),
             "startup_overhead_s": round(boxed["startup_s"] - plain["startup_s"], 4),
             "ratio_total": round(boxed["total_s"] / plain["total_s"], 3)}
    if "us_per_call" in boxed:
        ratio["us_per_call_bubblewrap"] = boxed["us_per_call"]
    return [*lines, ratio]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5, help="runs per mode (median kept)")
    args = parser.parse_args(argv)
    one = EngineConfig(n_drones=1, seed=1)
    sixteen = EngineConfig(n_drones=16, seed=1)
    for line in workload("startup", STARTUP, one, args.repeats):
        print(json.dumps(line), flush=True)
    script = (EXAMPLES / "grid_to_ring.py").read_text()
    for line in workload("grid_to_ring", script, sixteen, args.repeats):
        print(json.dumps(line), flush=True)
    embedded = _median([_embedded(EXAMPLES / "grid_to_ring.py", sixteen)
                        for _ in range(args.repeats)])
    print(json.dumps({"bench": "sandbox", "workload": "grid_to_ring", "mode": "embedded",
                      "n_drones": 16, **embedded}), flush=True)
    for line in workload("round_trip", ROUND_TRIP, one, args.repeats):
        print(json.dumps(line), flush=True)
    print(json.dumps({"bench": "sandbox", "workload": "round_trip", "mode": "embedded",
                      **_embedded_round_trip(one)}), flush=True)


if __name__ == "__main__":
    main()
