"""A session's life: a dropped connection ends it and the server cleans up (no thread, no
file); an assignment's scenario flown live is scored as the grader scores it; the frames of
a flying session reach any number of watchers."""

from __future__ import annotations

import asyncio
import os
import signal
import subprocess
import sys
import threading
import time

import pytest

from client_api import Show, TransportError
from planner.recording import DroneState, EventKind, Recording
from server.grading.grade import grade_scenario
from server.grading.loader import load_assignment
from server.settings import REPO_ASSIGNMENTS
from tests.live.test_flight import client_env, fly_client
from tests.server.seed import QUICK

LONG_FLIGHT = """
from client_api import connect
d = connect(0)
d.takeoff(2.0)
d.goto(0.0, 40.0, 2.0, speed=1.0)   # 40 s at show speed
"""


def start_long_flight(server, tmp_path, **variables: str) -> subprocess.Popen:
    """A client process flying LONG_FLIGHT (3 drones, show speed) as stu_a2."""
    script = tmp_path / "long.py"
    script.write_text(LONG_FLIGHT)
    env = client_env(server, server.token("stu_a2")[0], SHOWLAB_DRONES="3", SHOWLAB_SPEED="1",
                     **variables)
    return subprocess.Popen([sys.executable, str(script)], env=env, cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def flying_session(server, owner: str):
    """``owner``'s live session once it has flown 2 s of show time."""
    def flying():
        return [s for s in server.registry.live_sessions()
                if s.owner_name == owner and s.time_s > 2.0]
    # the module's first session also waits for the forkserver to preload the simulator
    wait_until(flying, timeout_s=120.0, what="the session to fly")
    return flying()[0]


def process_alive(pid: int) -> bool:
    """The process exists (a reaped one does not; a zombie's state is Z)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(") ")[-1][0] != "Z"
    except FileNotFoundError:
        return False


def wait_until(condition, timeout_s: float = 30.0, what: str = "") -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.05)


def test_a_client_killed_mid_show_ends_its_session_and_leaves_nothing_behind(server, tmp_path):
    proc = start_long_flight(server, tmp_path, SHOWLAB_KEEP="1")
    try:
        session = flying_session(server, "stu_a2")
        pid = session.process.pid
        assert process_alive(pid)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    wait_until(lambda: not session.live, what="the session to end")
    assert session.status == "disconnected"
    wait_until(lambda: session.process is None, what="the worker process to be reaped")
    assert session.time_s < 20.0  # stopped at once, not flown to its end
    assert not (server.data_dir / "sessions" / session.id).exists()
    assert not process_alive(pid)  # the engine is released
    assert not [t for t in threading.enumerate() if session.id in t.name]


def test_a_flying_session_s_pipe_is_read_by_the_event_loop_not_a_thread_of_its_own(
        server, tmp_path):
    proc = start_long_flight(server, tmp_path)
    try:
        session = flying_session(server, "stu_a2")
        assert process_alive(session.process.pid)
        assert not [t for t in threading.enumerate() if session.id in t.name]
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)


def test_a_worker_process_killed_mid_show_fails_its_session_only(server, tmp_path):
    proc = start_long_flight(server, tmp_path)
    try:
        session = flying_session(server, "stu_a2")
        pid = session.process.pid
        os.kill(pid, signal.SIGKILL)
        _, stderr = proc.communicate(timeout=60)
    finally:
        proc.kill()
        proc.wait(timeout=30)
    assert proc.returncode != 0
    assert "TransportError: the course server ended the session: the session's simulator " \
           "process stopped unexpectedly (exit code -9)" in stderr
    wait_until(lambda: not session.live, what="the session to end")
    assert session.status == "failed"
    wait_until(lambda: session.process is None, what="the worker process to be reaped")
    assert not process_alive(pid)
    assert not [t for t in threading.enumerate() if session.id in t.name]
    with server.bearer("stu_a2") as c:  # the server stays up, and flies the next one
        assert c.get(f"/sessions/{session.id}").json()["status"] == "failed"
    show = Show.remote(server.url, server.token("stu_a2")[0], drones=1, speed=0)
    show.connect(0).takeoff(1.0)
    show.finish()


CRASHING = """
from client_api import connect
d = connect(1)
d.takeoff(2.0)
raise RuntimeError("the script gave up")
"""


def test_a_script_that_raises_is_judged_and_landed_as_the_grader_does(server, tmp_path):
    token, _ = server.token("stu_a2")
    script = tmp_path / "crash.py"
    script.write_text(CRASHING)
    flown = fly_client(script, client_env(server, token, SHOWLAB_DRONES="2", SHOWLAB_SPEED="0",
                                          SHOWLAB_KEEP="1"))
    assert flown.returncode == 1 and "RuntimeError: the script gave up" in flown.stderr
    assert "showlab:" not in flown.stderr  # the show was finished, no connection error
    with server.bearer("stu_a2") as c:
        kept = next(s for s in c.get("/sessions").json()["items"] if s["recording"])
        got = c.get(f"/sessions/{kept['id']}/recording")
    (tmp_path / "r.npz").write_bytes(got.content)
    recording = Recording.load(tmp_path / "r.npz")
    assert recording.meta["script"] == {
        "name": "crash.py", "outcome": "error",
        "message": "your script stopped with RuntimeError: the script gave up"}
    landed = [e for e in recording.events if e.kind == EventKind.AUTO_LAND]
    assert landed and recording.state[-1, 1] == DroneState.LANDED


def test_a_dropped_connection_is_a_transport_error_naming_why(server):
    token, _ = server.token("stu_a2")
    show = Show.remote(server.url, token, drones=1, speed=0)
    with server.bearer("stu_a2") as c:
        assert c.delete(f"/sessions/{show.session.id}").status_code == 204
    with pytest.raises(TransportError, match="the course server ended the session: ended by "
                                             "stu_a2"):
        show.connect(0).takeoff(1.0)


def test_an_assignment_scenario_flown_live_is_scored_as_the_grader_scores_it(server):
    token, _ = server.token("stu_a")
    assignment = server.world.assignments["course-a", QUICK]
    loaded = load_assignment(REPO_ASSIGNMENTS / QUICK)
    solution = loaded.folder / "solution.py"
    env = client_env(server, token, SHOWLAB_ASSIGNMENT=str(assignment),
                     SHOWLAB_SCENARIO="calm", SHOWLAB_SPEED="0", SHOWLAB_KEEP="1")
    flown = fly_client(solution, env)
    assert flown.returncode == 0, flown.stderr
    with server.bearer("stu_a") as c:
        kept = next(s for s in c.get("/sessions").json()["items"]
                    if s["assignment_id"] == assignment)
    graded = grade_scenario(loaded, "calm", solution.read_text(), mode="none")
    assert kept["scenario"] == "calm" and kept["status"] == "finished"
    assert kept["score"] == pytest.approx(graded.result.points)
    assert kept["max_score"] == loaded.spec.max_points


def test_a_student_may_not_fly_a_hidden_test_scenario_live(server):
    token, _ = server.token("stu_a")
    assignment = server.world.assignments["course-a", QUICK]
    with pytest.raises(TransportError, match="no scenario 'slow-link' you may fly live; its "
                                             "validation scenarios: calm"):
        Show.remote(server.url, token, assignment=assignment, scenario="slow-link")
    other_course = server.world.assignments["course-b", QUICK]
    with pytest.raises(TransportError, match=f"no assignment {other_course}"):
        Show.remote(server.url, token, assignment=other_course, scenario="calm")


def test_bad_show_settings_are_the_embedded_simulators_value_errors(server):
    token, _ = server.token("stu_a")
    env = {"SHOWLAB_SERVER": server.url, "SHOWLAB_TOKEN": token, "SHOWLAB_DRONES": "many"}
    with pytest.raises(ValueError, match="SHOWLAB_DRONES='many' is not valid"):
        Show.from_env(env)


def test_every_watcher_gets_the_frames_of_a_flying_session(server):
    token, _ = server.token("stu_a2")
    show = Show.remote(server.url, token, drones=4, speed=0)
    session = server.registry.find(show.session.id, _owner(server, "stu_a2"))

    async def watch(n_frames: int) -> list:
        with session.hub.subscribe() as frames:
            got = []
            while len(got) < n_frames and (frame := await frames.next()) is not None:
                got.append(frame)
            return got

    async def watchers() -> list[list]:
        return await asyncio.gather(*(watch(5) for _ in range(8)))

    result: list = []
    thread = threading.Thread(target=lambda: result.append(asyncio.run(watchers())))
    thread.start()
    wait_until(lambda: session.hub.subscribers == 8, what="the watchers to subscribe")
    d = show.connect(2)
    d.takeoff(2.0)
    d.goto(3.0, 0.0, 2.0, speed=2.0)
    show.finish()
    thread.join(timeout=30)
    for frames in result[0]:
        assert len(frames) == 5
        assert [f.index for f in frames] == sorted({f.index for f in frames})
        last = frames[-1]
        assert last.pos.shape == (4, 3) and last.vel.shape == (4, 3)
        assert last.led.shape == (4, 3) and last.state.shape == (4,)
        assert last.t_s > 0.0


def _owner(server, username: str):
    from server.db.engine import make_engine, make_session_factory, transaction
    from server.db.models import User
    from server.sessions.people import principal

    engine = make_engine(server.database_url)
    try:
        with transaction(make_session_factory(engine)) as db:
            from sqlalchemy import select

            return principal(db, db.scalar(select(User).where(User.username == username)))
    finally:
        engine.dispose()


