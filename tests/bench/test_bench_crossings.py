"""bench/crossings.py bounces every message through the processes its mode names."""

from __future__ import annotations

import pytest

from tests.bench.loader import bench_module


@pytest.mark.parametrize("mode, crossings", [("direct", 2), ("relayed", 4)])
def test_a_run_bounces_its_round_trips_and_reaps_its_processes(mode, crossings):
    with bench_module("crossings") as bench:
        line = bench.run_once(mode, 200)
    assert line["crossings"] == crossings and line["round_trips"] == 200
    assert line["cpu_us_per_round_trip"] > 0 and line["wall_us_per_round_trip"] > 0


def test_the_command_line_prints_runs_then_the_ratio(capsys):
    import json

    with bench_module("crossings") as bench:
        bench.main(["--round-trips", "100", "--repeats", "1"])
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert [x["mode"] for x in lines] == ["direct", "relayed", "ratio"]
    assert lines[-1]["cpu_relayed_over_direct"] > 0
