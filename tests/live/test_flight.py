"""A script flown from a client process against the course server gives the embedded
recording bit for bit — commands, parallel blocks and telemetry, and the reactive calls
(on-board code, sense(), velocity setpoints from the ground) — and the session's recording is
kept, listed and downloadable."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from client_api import Show
from planner.recording import Recording
from server.runner.inprocess import fly_script
from server.sim.config import EngineConfig

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
SCRIPT = HERE / "flight_script.py"
#: The reactive calls' script; flown with 4 drones (SCRIPT with 5) to tell the sessions apart.
REACTIVE = HERE / "reactive_script.py"


def client_env(server, token: str, **variables: str) -> dict[str, str]:
    """The environment of a client process flying on ``server`` (no simulator variables
    leaking in from the test's own environment)."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("SHOWLAB_")}
    return {**env, "PYTHONPATH": str(ROOT), "SHOWLAB_SERVER": server.url,
            "SHOWLAB_TOKEN": token, **variables}


def fly_client(script: Path, env: dict[str, str], timeout_s: float = 120.0
               ) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, str(script)], env=env, capture_output=True,
                          text=True, timeout=timeout_s, cwd=script.parent)


@pytest.mark.parametrize(("script", "n"), [(SCRIPT, 5), (REACTIVE, 4)], ids=["calls", "reactive"])
def test_a_seeded_live_session_as_fast_as_possible_is_the_embedded_flight_bit_for_bit(
        server, tmp_path, capsys, script, n):
    token, _ = server.token("stu_a")
    env = client_env(server, token, SHOWLAB_DRONES=str(n), SHOWLAB_SEED="11",
                     SHOWLAB_FIDELITY="dynamic", SHOWLAB_LOSS="0.1", SHOWLAB_SPEED="0",
                     SHOWLAB_KEEP="1")
    flown = fly_client(script, env)
    assert flown.returncode == 0, flown.stderr
    with server.bearer("stu_a") as c:
        listed = c.get("/sessions").json()["items"]
        mine = [s for s in listed if s["keep"] and s["n_drones"] == n]
        assert mine and mine[0]["status"] == "finished", listed
        got = c.get(f"/sessions/{mine[0]['id']}/recording")
        assert got.status_code == 200, got.text
        assert c.get(f"/sessions/{mine[0]['id']}/report").json()["drones"] == n
    path = tmp_path / "live.npz"
    path.write_bytes(got.content)
    live = Recording.load(path)
    flown_here = fly_script(script, Show.from_config(EngineConfig(
        n_drones=n, seed=11, fidelity="dynamic", link={"loss_prob": 0.1})), spin_warning_s=None)
    outcome, embedded = flown_here.outcome, flown_here.recording
    assert outcome.outcome == "ok", outcome
    embedded.meta.pop("script")
    assert flown.stdout == capsys.readouterr().out  # the script saw the same show time
    for name in ("t", "pos", "vel", "led", "state"):
        a, b = getattr(live, name), getattr(embedded, name)
        assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes(), name
    assert live.events == embedded.events
    assert live.meta.pop("script") == {"name": script.name, "outcome": "ok", "message": None}
    assert live.meta == embedded.meta
    for key, values in embedded.link.items():
        np.testing.assert_array_equal(live.link[key], values)


def test_the_speed_factor_paces_show_time_to_the_wall_clock(server):
    token, _ = server.token("stu_a2")

    show = Show.remote(server.url, token, drones=1, speed=4.0)
    t0 = time.perf_counter()
    show.sleep(2.0)  # 2 s of show time at 4x: half a second of wall time
    wall = time.perf_counter() - t0
    show.finish()
    assert 0.4 <= wall < 2.0
