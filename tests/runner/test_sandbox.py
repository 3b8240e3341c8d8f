"""run_sandboxed on well-behaved scripts: the flight equals the embedded run bit for bit, the
outcomes a student reads, and the logged fallback where namespaces are not allowed."""

from __future__ import annotations

import errno
import logging
import os
import pwd
import socket
import textwrap

import pytest

from planner.recording import DroneState, EventKind
from server.runner import accounts, sandbox, seccomp
from server.runner.outcome import Outcome
from server.runner.run import run_sandboxed
from server.runner.sandbox import Limits
from server.sim.config import EngineConfig
from tests.runner.conftest import (
    FLY,
    assert_same_flight,
    embedded_recording,
    live_pids_with,
    needs_bwrap,
)

QUICK = Limits(wall_s=20.0)
FALLBACK_PROBE = ("import os\nfrom client_api import connect\nconnect(0).takeoff(1.0)\n"
                  "print(sorted(os.environ))\n")


@needs_bwrap
def test_a_sandboxed_script_flies_exactly_as_the_embedded_run(tmp_path):
    config = EngineConfig(n_drones=4, seed=3)
    result = run_sandboxed(FLY, config, QUICK, mode="bubblewrap")
    assert result.outcome is Outcome.OK, (result.message, result.stderr)
    assert result.isolation.mode == "bubblewrap" and not result.isolation.not_enforced
    assert result.stdout.startswith("time ") and result.stderr == ""
    assert_same_flight(result.recording, embedded_recording(FLY, config, tmp_path))
    assert result.recording.meta["script"]["outcome"] == "ok"
    assert result.timings["startup_s"] < result.timings["total_s"] < QUICK.wall_s
    host_cpu = [result.timings[f"{phase}_cpu_s"] for phase in ("start", "serve", "finish")]
    assert min(host_cpu) > 0 and sum(host_cpu) <= result.timings["total_s"]


@needs_bwrap
def test_a_script_error_is_reported_with_the_students_own_traceback():
    script = textwrap.dedent("""
        from client_api import connect
        def fly():
            connect(0).goto(1.0, 1.0, 1.0)
        fly()
    """)
    result = run_sandboxed(script, EngineConfig(n_drones=1), QUICK, mode="bubblewrap")
    assert result.outcome is Outcome.ERROR
    assert result.message.startswith("your script stopped with NotFlyingError: drone 0")
    assert 'script.py", line 4, in fly' in result.traceback_text
    assert "/opt/showlab" not in result.traceback_text  # no frame of client_api or the guest


@needs_bwrap
def test_after_a_script_error_the_grader_lands_the_drones_still_flying():
    script = textwrap.dedent("""
        from client_api import connect
        for i in range(3):
            connect(i).takeoff(2.0)
        1 / 0
    """)
    result = run_sandboxed(script, EngineConfig(n_drones=3), QUICK, mode="bubblewrap",
                           script_name="crash.py")
    recording = result.recording
    assert result.outcome is Outcome.ERROR
    assert recording.meta["script"] == {"name": "crash.py", "outcome": "error",
                                        "message": result.message}
    (landing,) = recording.events_of(EventKind.AUTO_LAND)
    assert sorted(landing.drones) == [0, 1, 2]
    assert set(recording.state[-1].tolist()) == {DroneState.LANDED}


@needs_bwrap
def test_the_show_time_limit_is_its_own_outcome():
    script = "from client_api import connect, sleep\nconnect(0).takeoff(1.0)\nsleep(100.0)\n"
    result = run_sandboxed(script, EngineConfig(n_drones=1, time_limit_s=5.0), QUICK,
                           mode="bubblewrap")
    assert result.outcome is Outcome.TIME_LIMIT and "time limit of 5 s" in result.message
    (landing,) = result.recording.events_of(EventKind.AUTO_LAND)  # then the show lands it
    assert landing.t_s == pytest.approx(5.0, abs=0.1)
    assert result.recording.state[-1, 0] == DroneState.LANDED


def test_without_namespaces_auto_falls_back_to_rlimits_and_logs_what_is_enforced(
        monkeypatch, caplog):
    monkeypatch.setattr(sandbox, "bubblewrap_problem", lambda: "namespaces are forbidden here")
    monkeypatch.setenv("SHOWLAB_TEST_SECRET", "hunter2")
    with caplog.at_level(logging.WARNING, logger="server.runner.sandbox"):
        result = run_sandboxed(FALLBACK_PROBE, EngineConfig(n_drones=1), QUICK)
    assert result.outcome is Outcome.OK, result.stderr
    assert result.isolation.mode == "rlimits"
    assert "namespaces are forbidden here; falling back to rlimits" in caplog.text
    assert "NOT enforced: file-system isolation" in caplog.text
    env = result.stdout.splitlines()[0]
    assert "SHOWLAB_TEST_SECRET" not in env and "SHOWLAB_PIPE_FD" in env
    assert result.recording.pos[:, 0, 2].max() == pytest.approx(1.0, abs=0.1)


@pytest.mark.skipif(seccomp.program() is None, reason="the seccomp filter is for x86-64 only")
def test_without_namespaces_the_seccomp_filter_keeps_the_script_off_the_network():
    server = socket.create_server(("127.0.0.1", 0))
    server.settimeout(0.5)
    try:
        script = FALLBACK_PROBE + textwrap.dedent(f"""
            import socket
            try:
                socket.create_connection(("127.0.0.1", {server.getsockname()[1]}), timeout=2)
                print("CONNECTED")
            except OSError as exc:
                print("REFUSED", exc.errno)
        """)
        result = run_sandboxed(script, EngineConfig(n_drones=1), QUICK, mode="rlimits")
        with pytest.raises(TimeoutError):
            server.accept()
    finally:
        server.close()
    assert result.outcome is Outcome.OK, result.stderr
    assert result.stdout.splitlines()[-1] == f"REFUSED {errno.EPERM}"
    assert "no network (socket() denied)" in result.isolation.enforced


def test_asking_for_bubblewrap_where_it_cannot_run_says_what_to_install(monkeypatch):
    monkeypatch.setattr(sandbox, "bubblewrap_problem",
                        lambda: "bubblewrap is not installed (apt-get install -y bubblewrap)")
    with pytest.raises(sandbox.SandboxUnavailable, match="apt-get install -y bubblewrap"):
        run_sandboxed("pass\n", EngineConfig(n_drones=1), QUICK, mode="bubblewrap")


@pytest.mark.skipif(os.geteuid() != 0, reason="the sandbox accounts are used only by root")
def test_as_root_the_script_runs_as_a_sandbox_account_without_root_groups():
    script = "import os\nprint(os.getuid(), os.getgid(), os.getgroups())\n"
    result = run_sandboxed(script, EngineConfig(n_drones=1), QUICK, mode="rlimits")
    uid, gid, groups = result.stdout.split(maxsplit=2)
    account = pwd.getpwuid(int(uid))
    assert account.pw_name.startswith(accounts.SANDBOX_USER) and account.pw_uid != 0
    assert int(gid) == account.pw_gid and groups == "[]\n"


@pytest.mark.skipif(os.geteuid() != 0, reason="the sandbox accounts are used only by root")
def test_without_namespaces_a_detached_child_dies_with_the_runs_account():
    script = textwrap.dedent("""
        import os
        if os.fork() == 0:
            os.setsid()
            os.execv("/usr/bin/sleep", ["sleep", "63.4242"])
    """)
    result = run_sandboxed(script, EngineConfig(n_drones=1), QUICK, mode="rlimits")
    assert result.outcome is Outcome.OK
    assert live_pids_with("63.4242") == []


def test_a_sandbox_that_cannot_start_is_the_machines_fault_not_the_students():
    with pytest.raises(sandbox.SandboxStartError, match="the sandbox did not start"):
        run_sandboxed("print('never runs')\n", EngineConfig(n_drones=1),
                      Limits(wall_s=20.0, memory_bytes=32 << 20), mode="rlimits")


def test_the_scripts_own_account_of_its_end_is_bounded_and_cannot_override_the_hosts():
    from client_api.protocol import ScriptEnded
    from server.runner.outcome import TEXT_CHARS, decide

    huge = ScriptEnded(ok=False, error_type="ValueError", message="x" * (10 * TEXT_CHARS),
                       traceback_text="y" * (10 * TEXT_CHARS))
    verdict = decide(limits=QUICK, timed_out=False, returncode=1, ended=huge, violation=None,
                     time_limit_s=60.0, time_limit_reached=False)
    assert verdict.outcome is Outcome.ERROR
    assert len(verdict.message) < TEXT_CHARS + 100 and len(verdict.traceback_text) < \
        TEXT_CHARS + 100
    claims_ok, exits = ScriptEnded(ok=True), ScriptEnded(ok=False, error_type="SystemExit")
    for observed, outcome in (({"timed_out": True}, Outcome.TIMEOUT),
                              ({"time_limit_reached": True}, Outcome.TIME_LIMIT),
                              ({"returncode": 128 + 24, "ended": None}, Outcome.TIMEOUT),  # XCPU
                              ({"returncode": 152, "ended": exits}, Outcome.ERROR),  # exit(152)
                              ({"returncode": 3}, Outcome.ERROR)):
        facts = {"timed_out": False, "returncode": 0, "time_limit_reached": False,
                 "ended": claims_ok, **observed}
        assert decide(limits=QUICK, violation=None, time_limit_s=60.0, **facts).outcome \
            is outcome, observed
