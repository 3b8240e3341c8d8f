"""bench/live_layers.py flies the same flight on each wire and compares them to the bare one."""

from __future__ import annotations

import json

import pytest

from tests.bench.loader import bench_module

pytestmark = pytest.mark.slow


def test_every_mode_flies_the_flight_and_the_ratio_compares_them(capsys):
    with bench_module("live_layers") as bench:
        bench.main(["--sessions", "2", "--rounds", "1"])
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert [x["mode"] for x in lines] == ["bare", "websocket", "threads", "ratio"]
    for line in lines[:3]:
        assert line["span_s"] > 0 and line["client_cpu_us_per_request"] > 0, line
    assert lines[-1]["websocket_over_bare"] > 0 and lines[-1]["threads_over_bare"] > 0
