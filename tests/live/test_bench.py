"""bench/live.py flies real sessions and embedded flights and prints its figures."""

from __future__ import annotations

import pytest

from tests.bench.loader import bench_module

pytestmark = pytest.mark.slow


def test_the_live_benchmark_measures_both_modes_on_a_small_load():
    with bench_module("live") as live:
        *modes, ratio = live.run(sessions=2, drones=3, fidelity="kinematic", rounds=2)
    assert [(m["mode"], m["round"]) for m in modes] == [
        ("network", 1), ("embedded", 1), ("network", 2), ("embedded", 2)]
    network, embedded = modes[2:]  # the second round: its CPU counts only its own sessions
    assert len(ratio["embedded_over_network_rounds"]) == 2
    assert network["show_s"] == embedded["show_s"] > 5.0  # the same flights
    assert network["commands"] == 2 * 3 * 8  # takeoff, 3 x (led + goto), land per drone
    assert 0 < network["command_rtt_ms_p50"] <= network["command_rtt_ms_p99"]
    assert ratio["embedded_over_network"] > 0 and "load_1min_before" in ratio
    # the CPU per request on each side, and the network's total against the embedded one's
    for side in ("client", "client_calls", "client_websocket", "workers"):
        assert network[f"cpu_us_per_request_{side}"] > 0, side
    # the server only opens and closes the sessions (the workers hold the sockets): a few
    # clock ticks, or none
    assert network["cpu_us_per_request_server"] >= 0
    assert network["cpu_us_per_request_client_websocket"] <= \
        network["cpu_us_per_request_client_calls"] <= network["cpu_us_per_request_client"]
    assert embedded["cpu_us_per_request_total"] > 0 and ratio["cpu_over_embedded"] > 0
