"""bench/grading.py: ``--quick`` grades a real burst on a loopback server and prints its
figures; a run that was not graded stops the benchmark; the polling is bounded; the server it
started is stopped by PID whatever happens."""

from __future__ import annotations

import json
import os

import pytest

from server.accounts.demo import DemoLogin, format_logins
from tests.bench.loader import bench_module


@pytest.fixture(scope="module")
def bench_grading():
    with bench_module("grading") as module:
        yield module


@pytest.fixture
def started(bench_grading, monkeypatch):
    """The servers the benchmark starts, with the PID each had."""
    servers: list[tuple[object, int]] = []

    class Recorded(bench_grading.LiveServer):
        def start(self, timeout_s: float = 60.0):
            super().start(timeout_s)
            servers.append((self, self.proc.pid))
            return self

    monkeypatch.setattr(bench_grading, "LiveServer", Recorded)
    return servers


def assert_stopped(servers: list[tuple[object, int]]) -> None:
    assert len(servers) == 1
    server, pid = servers[0]
    assert server.proc is None
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)


def test_quick_mode_grades_a_burst_and_stops_the_server(bench_grading, started, capsys):
    bench_grading.main(["--quick"])
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    ratio = next(x for x in lines if x.get("ratio") == "bubblewrap/none")
    assert ratio["goal_met"] == (ratio["overhead_s"] < 0.3)
    grade = next(x for x in lines if x.get("mode") == "grade_scenario")
    assert grade["total_s"] == pytest.approx(grade["sandbox_s"] + grade["scoring_s"], abs=1e-3)
    cpu = next(x for x in lines if x.get("mode") == "cpu")
    phases = ("sandbox_start", "serve", "finish", "scoring", "artefacts")
    assert cpu["grader_cpu_s"] == pytest.approx(sum(cpu[f"{p}_cpu_s"] for p in phases),
                                                abs=1e-3)
    assert cpu["serve_cpu_s"] > 0 and cpu["guest_cpu_s"] > 0.1  # an interpreter with numpy
    assert cpu["run_cpu_s"] == pytest.approx(cpu["grader_cpu_s"] + cpu["guest_cpu_s"], abs=1e-3)
    burst = lines[-1]
    assert (burst["workload"], burst["submissions"], burst["runs"]) == ("burst", 4, 8)
    assert 0 < burst["latency_p50_s"] <= burst["latency_p99_s"] <= burst["graded_s"]
    assert burst["runs_per_min"] == pytest.approx(8 / burst["graded_s"] * 60, rel=0.01)
    assert burst["mean_score"] > 90        # the reference solution, graded for real
    assert burst["goal_graded_s"] == 7.2  # 3 minutes for 100 students, scaled to 4
    assert_stopped(started)


def test_the_server_is_stopped_when_the_burst_fails(bench_grading, started, monkeypatch):
    def no_assignment(staff):
        raise SystemExit("bench/grading.py: no such assignment")

    monkeypatch.setattr(bench_grading, "assignment_id", no_assignment)
    with pytest.raises(SystemExit, match="no such assignment"):
        bench_grading.burst(3, 1, "print('hi')\n", timeout_s=5.0)
    assert_stopped(started)


def test_a_run_that_was_not_graded_stops_the_benchmark(bench_grading):
    runs = [{"id": 1, "scenario": "calm", "status": "done", "failure_reason": None},
            {"id": 2, "scenario": "windy", "status": "failed",
             "failure_reason": "the sandbox did not start"}]
    with pytest.raises(SystemExit, match=r"run 2 \(windy\) is failed: the sandbox did not"):
        bench_grading.check_runs(runs)


def test_polling_gives_up_at_the_timeout(bench_grading):
    class Queued:
        def __init__(self):
            self.gets = 0

        def get(self, path):
            self.gets += 1
            return type("Answer", (), {"json": lambda _: {"status": "queued"}})()

    staff, sleeps = Queued(), []
    with pytest.raises(SystemExit, match="12 of 12 submissions not graded within 0 s"):
        bench_grading.wait_done(staff, list(range(12)), timeout_s=0.0, sleep=sleeps.append)
    assert staff.gets == bench_grading.POLL_BATCH and sleeps == []   # one bounded sweep


def test_demo_logins_are_read_from_what_serve_prints(bench_grading):
    printed = format_logins([DemoLogin("instructor", "pw-i", "instructor"),
                             DemoLogin("alice", "pw-a", "student")], "http://127.0.0.1:1")
    output = f"INFO: starting\n{printed}\nINFO: Uvicorn running\n"
    assert bench_grading.demo_logins(output) == {"instructor": ("instructor", "pw-i"),
                                                 "alice": ("student", "pw-a")}
    with pytest.raises(SystemExit, match="no demo logins"):
        bench_grading.demo_logins("INFO: starting\n")


def test_percentiles_are_observed_values_by_nearest_rank(bench_grading):
    hundred = [float(x) for x in range(100, 0, -1)]
    assert bench_grading.percentile(hundred, 50) == 50.0
    assert bench_grading.percentile(hundred, 99) == 99.0
    assert bench_grading.percentile(hundred[:10], 99) == 100.0
    assert bench_grading.percentile([3.0], 50) == 3.0
