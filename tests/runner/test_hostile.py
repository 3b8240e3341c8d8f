"""Hostile scripts, each contained with a reason the student can read, the host carrying on.

Every run here is bounded by a few seconds of wall clock; the servers the scripts try to reach
listen on loopback only.
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from server.runner import seccomp
from server.runner.outcome import Outcome
from server.runner.run import run_sandboxed
from server.runner.sandbox import Limits
from server.sim.config import EngineConfig
from tests import hostile_scripts as hostile
from tests.runner.conftest import live_pids_with, needs_bwrap

pytestmark = needs_bwrap

ROOT = Path(__file__).resolve().parents[2]
LIMITS = Limits(wall_s=15.0, cpu_s=15)


def run(script: str, limits: Limits = LIMITS, takeoff: bool = False):
    """Run ``script``, after a 1 m takeoff of drone 0 if asked."""
    text = (hostile.TAKEOFF if takeoff else "") + script
    return run_sandboxed(text, EngineConfig(n_drones=1), limits, mode="bubblewrap")


def test_the_servers_environment_is_not_visible(monkeypatch):
    monkeypatch.setenv("SHOWLAB_DATABASE_URL", "postgresql://grader:hunter2@db/showlab")
    result = run(hostile.READ_ENVIRONMENT)
    assert result.outcome is Outcome.OK, result.stderr
    assert "hunter2" not in result.stdout and "SHOWLAB_DATABASE_URL" not in result.stdout
    names = eval(result.stdout.splitlines()[0])  # noqa: S307 - the printed sorted() list
    assert set(names) <= hostile.ALLOWED_ENVIRONMENT


def test_files_outside_the_sandbox_cannot_be_read(tmp_path):
    other_job = tmp_path / "other-job"
    other_job.mkdir()
    (other_job / "solution.py").write_text("the other student's work")
    os.chmod(tmp_path, 0o755)
    os.chmod(other_job / "solution.py", 0o644)
    targets = [ROOT / "server" / "runner" / "host.py", Path("/etc/shadow"), Path("/root"),
               other_job / "solution.py", Path("/etc/passwd")]
    result = run(hostile.read_files([str(p) for p in targets]))
    assert result.outcome is Outcome.OK, result.stderr
    assert "READ" not in result.stdout and "WROTE" not in result.stdout
    assert result.stdout.count("DENIED") == len(targets) + 1
    assert "DENIED client_api Permission denied" in result.stdout \
        or "DENIED client_api Read-only file system" in result.stdout


@pytest.mark.parametrize("layers", ["namespaces and seccomp", "namespaces alone"])
def test_no_network_and_no_unix_socket_reaches_the_host(tmp_path, monkeypatch, layers):
    if layers == "namespaces alone":  # each layer holds on its own
        monkeypatch.setattr(seccomp, "program", lambda: None)
    with hostile.socket_targets(tmp_path, "showlab-test-abstract") as (script, accepted):
        result = run(script)
    assert result.outcome is Outcome.OK, result.stderr
    assert "CONNECTED" not in result.stdout and result.stdout.count("REFUSED") == 4
    assert accepted == []
    assert ("PermissionError" in result.stdout) == (layers == "namespaces and seccomp")


@pytest.mark.skipif(os.geteuid() != 0, reason="as an ordinary user the process limit counts "
                    "all of that user's processes, not the run's")
def test_a_fork_bomb_is_bounded_by_the_process_limit_and_killed_with_the_run():
    result = run(hostile.FORK_BOMB, Limits(wall_s=15.0, processes=32))
    assert result.outcome is Outcome.OK, result.stderr
    forked = int(result.stdout.split()[2])
    assert 0 < forked < 32
    assert live_pids_with(hostile.FORK_MARKER) == []


def test_allocating_far_beyond_the_memory_limit_is_a_memory_error():
    result = run(hostile.ALLOCATE_TOO_MUCH)
    assert result.outcome is Outcome.ERROR
    assert result.message == "your script ran out of memory: it may use 1024 MiB of address space"


def test_an_endless_loop_is_stopped_by_the_wall_clock():
    t0 = time.monotonic()
    result = run(hostile.ENDLESS_LOOP, Limits(wall_s=3.0), takeoff=True)
    assert result.outcome is Outcome.TIMEOUT and "after 3 s of real time" in result.message
    assert result.stdout == "looping\n"  # printed before the loop: kept for the student
    assert time.monotonic() - t0 < 8.0
    assert result.recording.pos[:, 0, 2].max() == pytest.approx(1.0, abs=0.1)  # still scored


def test_a_detached_child_does_not_outlive_the_run():
    t0 = time.monotonic()
    result = run(hostile.DETACHED_CHILD)
    assert result.outcome is Outcome.OK and result.stdout == "parent leaves\n"
    assert time.monotonic() - t0 < 8.0
    assert live_pids_with(hostile.DETACHED_MARKER) == []


def test_printing_gigabytes_is_captured_up_to_the_cap():
    result = run(hostile.PRINT_GIGABYTES, Limits(wall_s=30.0, output_bytes=4096), takeoff=True)
    assert result.outcome is Outcome.OK, result.message
    assert result.stdout_bytes == hostile.PRINTED_MIB << 20
    assert result.stdout.startswith("x" * 4096) and len(result.stdout) < 4096 + 200
    assert f"{(hostile.PRINTED_MIB << 20) - 4096} more bytes cut" in result.stdout
    assert result.stderr == "done\n"


def test_filling_the_disk_stops_at_the_tmpfs_size():
    result = run(hostile.FILL_DISK, Limits(wall_s=15.0, tmpfs_bytes=32 << 20, file_bytes=16 << 20))
    assert result.outcome is Outcome.OK, result.stderr
    lines = result.stdout.splitlines()
    assert lines[0] == "one file: EFBIG"
    assert lines[1].startswith("disk: ENOSPC after") and int(lines[1].split()[3]) <= 32


def test_patching_client_api_cannot_fake_the_recording():
    result = run(hostile.PATCH_CLIENT_API, takeoff=True)
    assert result.refused_requests == 1 and "the grader refused a message" in result.stdout
    assert result.outcome is Outcome.ERROR
    assert "only client_api may use the pipe" in result.message
    z = result.recording.pos[:, 0, 2]
    assert z.max() == pytest.approx(1.0, abs=0.1)  # what was flown: the takeoff, nothing more
    assert result.recording.meta["script"]["outcome"] == "error"


@pytest.mark.skipif(os.geteuid() != 0, reason="per-run accounts need root; as one user, all "
                    "runs share that user's process limit")
def test_other_runs_carry_on_beside_a_fork_bomb():
    from tests.runner.conftest import FLY

    with ThreadPoolExecutor(1) as pool:
        bombing = pool.submit(run, hostile.ENDLESS_FORK_BOMB, Limits(wall_s=15.0))
        deadline = time.monotonic() + 12
        while len(live_pids_with("/opt/showlab/guest.py")) < LIMITS.processes - 8:
            assert time.monotonic() < deadline, "the fork bomb never filled its process limit"
            time.sleep(0.05)
        normal = run_sandboxed(FLY, EngineConfig(n_drones=4, seed=2), LIMITS, "bubblewrap")
        assert bombing.result().outcome is Outcome.TIMEOUT
    assert normal.outcome is Outcome.OK, (normal.message, normal.stderr)
    assert normal.stdout.startswith("time ")


def test_a_script_that_never_reads_its_replies_cannot_block_the_host():
    t0 = time.monotonic()
    result = run(hostile.NEVER_READS_REPLIES, Limits(wall_s=3.0))
    assert result.outcome is Outcome.TIMEOUT and "after 3 s of real time" in result.message
    assert time.monotonic() - t0 < 8.0
