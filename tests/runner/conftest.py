"""Shared pieces of the runner tests: a small show script, the embedded run to compare with,
a search for live processes, and the marker that skips sandbox tests where bubblewrap is not
installed."""

from __future__ import annotations

import shutil
import textwrap
from pathlib import Path

import numpy as np
import pytest

from client_api.show import Show
from server.runner.inprocess import fly_script

needs_bwrap = pytest.mark.skipif(
    shutil.which("bwrap") is None,
    reason="bubblewrap is not installed (apt-get install -y bubblewrap; scripts/test.sh does "
           "it as root, as CI does)")

#: Four drones, blocking and non-blocking calls, telemetry, a parallel block, sleep, LEDs.
FLY = textwrap.dedent("""
    from client_api import connect, current_show, parallel, sleep, wait
    show = current_show()
    drones = [show.connect(i) for i in range(show.n_drones)]
    with parallel():
        for d in drones:
            d.takeoff(2.0 + 0.5 * d.id)
            d.set_led(255, 40 * d.id, 0)
    for d in drones:
        x, y, z = d.get_position()
        d.goto(x + 3.0, y, z, speed=2.5, wait=False)
    sleep(0.7)
    wait()
    print("time", round(show.time_s, 3), drones[1].get_telemetry().state)
    with parallel():
        for d in drones:
            d.land()
""")


def embedded_recording(script_text: str, config, tmp_path: Path):
    """The recording ``showlab run`` makes of the script: in this process, no pipe."""
    path = tmp_path / "embedded.py"
    path.write_text(script_text)
    flown = fly_script(path, Show.from_config(config), spin_warning_s=None)
    assert flown.outcome.ok, flown.outcome.traceback_text
    return flown.recording


def assert_same_flight(a, b) -> None:
    """Bit for bit: samples, states, LEDs, events and link statistics."""
    for name in ("t", "pos", "vel", "led", "state"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert [e.to_dict() for e in a.events] == [e.to_dict() for e in b.events]
    assert a.link.keys() == b.link.keys()
    for key in a.link:
        assert np.array_equal(a.link[key], b.link[key]), key


def live_pids_with(marker: str) -> list[int]:
    """Live processes on this machine whose command line contains ``marker``."""
    found = []
    for entry in Path("/proc").iterdir():
        try:
            cmdline = (entry / "cmdline").read_bytes()
            state = (entry / "stat").read_text().rsplit(")", 1)[1].split()[0]
        except (OSError, IndexError):
            continue
        if marker.encode() in cmdline and state != "Z":
            found.append(int(entry.name))
    return found
