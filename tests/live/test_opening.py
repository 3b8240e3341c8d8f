"""Opening a session does not stall the server: its worker process starts off the event loop
(the forkserver forks it, and the first time preloads the simulator, seconds of work)."""

from __future__ import annotations

import subprocess
import sys
import time

import server.sessions.session as session_module
from server.sessions.process import ShowProcess
from tests.live.test_flight import client_env
from tests.live.test_lifecycle import LONG_FLIGHT, wait_until

#: How long the stand-in forkserver takes to start a session's process, s.
SLOW_START_S = 8.0


class SlowShowProcess(ShowProcess):
    def __init__(self, *args, **kwargs) -> None:
        time.sleep(SLOW_START_S)
        super().__init__(*args, **kwargs)


def test_the_server_answers_while_a_sessions_process_starts(server, tmp_path, monkeypatch):
    monkeypatch.setattr(session_module, "ShowProcess", SlowShowProcess)
    script = tmp_path / "long.py"
    script.write_text(LONG_FLIGHT)
    env = client_env(server, server.token("stu_a2")[0], SHOWLAB_DRONES="3", SHOWLAB_SPEED="1")
    proc = subprocess.Popen([sys.executable, str(script)], env=env, cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_until(lambda: [s for s in server.registry.live_sessions()
                            if s.owner_name == "stu_a2"], what="the session to open")
        with server.client() as c:
            t0 = time.monotonic()
            assert c.get("/healthz").status_code == 200
            answered_s = time.monotonic() - t0
        session = server.registry.live_sessions()[0]
        assert session.process is None  # still starting: the answer did not wait for it
        assert answered_s < SLOW_START_S / 2
    finally:
        proc.kill()
        proc.communicate(timeout=30)
    wait_until(lambda: not server.registry.live_sessions(), timeout_s=60,
               what="the session to end")
