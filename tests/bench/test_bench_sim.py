"""bench/sim.py flies the workload its docstring describes: every command accepted, and a
refused command stops the benchmark instead of printing a figure."""

from __future__ import annotations

import pytest

from client_api.protocol import Goto
from server.sim.config import EngineConfig
from server.sim.engine import Engine
from tests.bench.loader import bench_module


@pytest.fixture(scope="module")
def bench_sim():
    with bench_module("sim") as module:
        yield module


@pytest.mark.parametrize("n", [1, 10, 100])
def test_every_command_of_the_workload_is_flown(bench_sim, n):
    line = bench_sim._engine_run_once("kinematic", n, show_s=15.0)
    assert line["drones_at_target_at_end"] == n


def test_a_refused_command_stops_the_benchmark(bench_sim):
    engine = Engine(EngineConfig(n_drones=1))
    too_fast_before_takeoff = Goto(drone=0, x_m=1.0, y_m=0.0, z_m=5.0, speed_mps=2.0)
    with pytest.raises(SystemExit, match="drone 0's Goto failed"):
        bench_sim._submit_accepted(engine, too_fast_before_takeoff)


def test_the_obstacle_workload_flies_past_its_towers_and_reports_the_ratio(bench_sim):
    line = bench_sim._engine_run_once("kinematic", 100, show_s=15.0, obstacles=20)
    assert line["drones_at_target_at_end"] == 100 and line["obstacles"] == 20
    assert line["wall_share"]["obstacles"] > 0
    ratio = bench_sim.obstacle_ratio({**line, "realtime_factor": 50.0, "obstacles": 0}, line)
    assert ratio["slowdown_with_over_without"] == round(50.0 / line["realtime_factor"], 3)
