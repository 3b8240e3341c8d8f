"""``showlab run --view``: the browser view is up before the script flies, the show starts when the
first browser connects, and the view stays for playback."""

from __future__ import annotations

import os
import re
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

from tests.viewer.viser_client import viser_client

REPO = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _read_until(proc: subprocess.Popen, pattern: str, timeout_s: float) -> str:
    """Lines of the process's stdout up to the first one matching ``pattern``."""
    seen = []
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        seen.append(line)
        if re.search(pattern, line):
            return "".join(seen)
    raise AssertionError(f"no line matching {pattern!r} within {timeout_s} s: {''.join(seen)}")


def _get(port: int) -> str:
    with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=10) as response:
        assert response.status == 200
        return response.read().decode("utf-8", "replace")


def test_view_serves_the_live_flight_then_the_playback(tmp_path: Path):
    script = tmp_path / "hop.py"
    script.write_text("from client_api import connect\n"
                      "d = connect(0)\nd.takeoff(2.0)\n"
                      "d.goto(2.0, 0.0, 2.0, speed=2.0)\nd.land()\n")
    port = _free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "server.cli", "run", str(script), "--fidelity", "kinematic",
         "--view", "--port", str(port), "--out", str(tmp_path / "out")],
        cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        env={**os.environ, "PYTHONPATH": str(REPO)})  # this tree's code, whatever is installed
    try:
        _read_until(proc, r"the show starts when the page opens", timeout_s=60)
        assert "<html" in _get(port).lower()  # the viewer is up before anything flies
        time.sleep(5.0)  # nobody looks: the show waits
        assert not (tmp_path / "out").exists()
        with viser_client(port):  # the first browser
            started = time.monotonic()
            out = _read_until(proc, r"keeps the show for playback", timeout_s=120)
        # paced to the wall clock from the first browser on: ~7 s of show take about that long
        assert time.monotonic() - started > 6.0
        assert "closest approach" in out
        assert "<html" in _get(port).lower()
        assert (tmp_path / "out" / "recording.npz").exists()
    finally:
        proc.terminate()
        proc.wait(timeout=20)
