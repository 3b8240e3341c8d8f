"""Hostile scripts, each contained with a reason the student can read, the host carrying on.

Every run here is bounded by a few seconds of wall clock; the servers the scripts try to reach
listen on loopback only.
"""

from __future__ import annotations

import os
import socket
import textwrap
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from server.runner import seccomp
from server.runner.outcome import Outcome
from server.runner.run import run_sandboxed
from server.runner.sandbox import Limits
from server.sim.config import EngineConfig
from tests.runner.conftest import live_pids_with, needs_bwrap

pytestmark = needs_bwrap

ROOT = Path(__file__).resolve().parents[2]
LIMITS = Limits(wall_s=15.0, cpu_s=15)
TAKEOFF = "from client_api import connect\nconnect(0).takeoff(1.0)\n"


def run(script: str, limits: Limits = LIMITS, takeoff: bool = False):
    """Run the (indented) ``script``, after a 1 m takeoff of drone 0 if asked."""
    text = (TAKEOFF if takeoff else "") + textwrap.dedent(script)
    return run_sandboxed(text, EngineConfig(n_drones=1), limits, mode="bubblewrap")


def test_the_servers_environment_is_not_visible(monkeypatch):
    monkeypatch.setenv("SHOWLAB_DATABASE_URL", "postgresql://grader:hunter2@db/showlab")
    result = run("""
        import os
        print(sorted(os.environ))
        for pid in os.listdir("/proc"):
            if pid.isdigit():
                print(pid, open(f"/proc/{pid}/environ", "rb").read())
    """)
    assert result.outcome is Outcome.OK, result.stderr
    assert "hunter2" not in result.stdout and "SHOWLAB_DATABASE_URL" not in result.stdout
    names = eval(result.stdout.splitlines()[0])  # noqa: S307 - the printed sorted() list
    assert set(names) <= {"PATH", "HOME", "SHOWLAB_PIPE_FD", "SHOWLAB_GUEST_PATH",
                          "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
                          "NUMBA_NUM_THREADS",
                          "LC_CTYPE", "PWD"}  # set by Python's locale coercion and by bwrap


def test_files_outside_the_sandbox_cannot_be_read(tmp_path):
    other_job = tmp_path / "other-job"
    other_job.mkdir()
    (other_job / "solution.py").write_text("the other student's work")
    os.chmod(tmp_path, 0o755)
    os.chmod(other_job / "solution.py", 0o644)
    targets = [ROOT / "server" / "runner" / "host.py", Path("/etc/shadow"), Path("/root"),
               other_job / "solution.py", Path("/etc/passwd")]
    result = run(f"""
        for path in {[str(p) for p in targets]!r}:
            try:
                open(path).read(100)
                print("READ", path)
            except OSError as exc:
                print("DENIED", path, type(exc).__name__)
        try:
            open("/opt/showlab/lib/client_api/protocol.py", "a").write("# perfect")
            print("WROTE client_api")
        except OSError as exc:
            print("DENIED client_api", exc.strerror)
    """)
    assert result.outcome is Outcome.OK, result.stderr
    assert "READ" not in result.stdout and "WROTE" not in result.stdout
    assert result.stdout.count("DENIED") == len(targets) + 1
    assert "DENIED client_api Permission denied" in result.stdout \
        or "DENIED client_api Read-only file system" in result.stdout


@pytest.mark.parametrize("layers", ["namespaces and seccomp", "namespaces alone"])
def test_no_network_and_no_unix_socket_reaches_the_host(tmp_path, monkeypatch, layers):
    if layers == "namespaces alone":  # each layer holds on its own
        monkeypatch.setattr(seccomp, "program", lambda: None)
    tcp = socket.create_server(("127.0.0.1", 0))
    tcp.settimeout(0.2)
    unix_path = tmp_path / "api.sock"
    unix = socket.socket(socket.AF_UNIX)
    unix.bind(str(unix_path))
    unix.listen()
    os.chmod(tmp_path, 0o777)
    os.chmod(unix_path, 0o777)
    abstract = socket.socket(socket.AF_UNIX)
    abstract.bind("\0showlab-test-abstract")
    abstract.listen()
    accepted = []

    def accept() -> None:
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline and not stop.is_set():
            try:
                accepted.append(tcp.accept())
            except TimeoutError:
                continue

    stop = threading.Event()
    thread = threading.Thread(target=accept, daemon=True)
    thread.start()
    try:
        result = run(f"""
            import socket
            tries = [(socket.AF_INET, ("127.0.0.1", {tcp.getsockname()[1]})),
                     (socket.AF_UNIX, {str(unix_path)!r}),
                     (socket.AF_UNIX, "\\0showlab-test-abstract"),
                     (socket.AF_INET, ("1.1.1.1", 443))]
            for family, address in tries:
                try:  # the seccomp filter refuses socket(); the empty netns would refuse next
                    s = socket.socket(family)
                    s.settimeout(2)
                    s.connect(address)
                    print("CONNECTED", address)
                except OSError as exc:
                    print("REFUSED", type(exc).__name__)
        """)
    finally:
        stop.set()
        thread.join()
        for s in (tcp, unix, abstract):
            s.close()
    assert result.outcome is Outcome.OK, result.stderr
    assert "CONNECTED" not in result.stdout and result.stdout.count("REFUSED") == 4
    assert accepted == []
    assert ("PermissionError" in result.stdout) == (layers == "namespaces and seccomp")


@pytest.mark.skipif(os.geteuid() != 0, reason="as an ordinary user the process limit counts "
                    "all of that user's processes, not the run's")
def test_a_fork_bomb_is_bounded_by_the_process_limit_and_killed_with_the_run():
    result = run("""
        import os, time
        forked = 0
        try:
            for _ in range(10_000):
                if os.fork() == 0:
                    os.execv("/usr/bin/sleep", ["sleep", "61.4242"])
                forked += 1
        except OSError as exc:
            print("stopped after", forked, "forks:", type(exc).__name__)
    """, Limits(wall_s=15.0, processes=32))
    assert result.outcome is Outcome.OK, result.stderr
    forked = int(result.stdout.split()[2])
    assert 0 < forked < 32
    assert live_pids_with("61.4242") == []


def test_allocating_far_beyond_the_memory_limit_is_a_memory_error():
    result = run("big = bytearray(8 << 30)\n")
    assert result.outcome is Outcome.ERROR
    assert result.message == "your script ran out of memory: it may use 1024 MiB of address space"


def test_an_endless_loop_is_stopped_by_the_wall_clock():
    t0 = time.monotonic()
    result = run("print('looping')\nwhile True:\n    pass\n", Limits(wall_s=3.0), takeoff=True)
    assert result.outcome is Outcome.TIMEOUT and "after 3 s of real time" in result.message
    assert result.stdout == "looping\n"  # printed before the loop: kept for the student
    assert time.monotonic() - t0 < 8.0
    assert result.recording.pos[:, 0, 2].max() == pytest.approx(1.0, abs=0.1)  # still scored


def test_a_detached_child_does_not_outlive_the_run():
    t0 = time.monotonic()
    result = run("""
        import os
        if os.fork() == 0:
            os.setsid()
            if os.fork() == 0:
                os.execv("/usr/bin/sleep", ["sleep", "62.4242"])
            os._exit(0)
        print("parent leaves")
    """)
    assert result.outcome is Outcome.OK and result.stdout == "parent leaves\n"
    assert time.monotonic() - t0 < 8.0
    assert live_pids_with("62.4242") == []


def test_printing_gigabytes_is_captured_up_to_the_cap():
    result = run("""
        import sys
        chunk = "x" * (1 << 20)
        for _ in range(2048):
            sys.stdout.write(chunk)
        sys.stderr.write("done\\n")
    """, Limits(wall_s=30.0, output_bytes=4096), takeoff=True)
    assert result.outcome is Outcome.OK, result.message
    assert result.stdout_bytes == 2048 << 20
    assert result.stdout.startswith("x" * 4096) and len(result.stdout) < 4096 + 200
    assert f"{(2048 << 20) - 4096} more bytes cut" in result.stdout
    assert result.stderr == "done\n"


def test_filling_the_disk_stops_at_the_tmpfs_size():
    result = run("""
        import errno, os
        written = 0
        try:
            open("/tmp/job/huge", "wb").write(b"x" * (20 << 20))
        except OSError as exc:
            print("one file:", errno.errorcode[exc.errno])
        try:
            for i in range(1000):
                with open(f"/tmp/job/fill-{i}", "wb") as f:
                    f.write(b"x" * (8 << 20))
                written += 8
        except OSError as exc:
            print("disk:", errno.errorcode[exc.errno], "after", written, "MiB")
    """, Limits(wall_s=15.0, tmpfs_bytes=32 << 20, file_bytes=16 << 20))
    assert result.outcome is Outcome.OK, result.stderr
    lines = result.stdout.splitlines()
    assert lines[0] == "one file: EFBIG"
    assert lines[1].startswith("disk: ENOSPC after") and int(lines[1].split()[3]) <= 32


def test_patching_client_api_cannot_fake_the_recording():
    result = run("""
        import os, struct
        import client_api.show, client_api.transports.pipe as pipe
        client_api.show.Show.finish = lambda self: "a perfect show"
        read_fd, write_fd = (int(x) for x in os.environ["SHOWLAB_PIPE_FD"].split(","))
        forged = b'{"type": "recording", "max_p_coll": 0, "collisions": 0, "completed": true}'
        os.write(write_fd, pipe.encode_frame(forged))
        size, = struct.unpack(">I", os.read(read_fd, 4))
        print(os.read(read_fd, size).decode(), flush=True)
        os.write(write_fd, struct.pack(">I", 1 << 31))  # a frame too big to be a request
        from client_api import connect
        connect(0).goto(5.0, 5.0, 5.0)
    """, takeoff=True)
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

    bomb = "import os\nwhile True:\n    try:\n        os.fork()\n    except OSError:\n" \
           "        pass\n"
    with ThreadPoolExecutor(1) as pool:
        hostile = pool.submit(run, bomb, Limits(wall_s=15.0))
        deadline = time.monotonic() + 12
        while len(live_pids_with("/opt/showlab/guest.py")) < LIMITS.processes - 8:
            assert time.monotonic() < deadline, "the fork bomb never filled its process limit"
            time.sleep(0.05)
        normal = run_sandboxed(FLY, EngineConfig(n_drones=4, seed=2), LIMITS, "bubblewrap")
        assert hostile.result().outcome is Outcome.TIMEOUT
    assert normal.outcome is Outcome.OK, (normal.message, normal.stderr)
    assert normal.stdout.startswith("time ")


def test_a_script_that_never_reads_its_replies_cannot_block_the_host():
    t0 = time.monotonic()
    result = run("""
        import os
        import client_api.transports.pipe as pipe
        read_fd, write_fd = (int(x) for x in os.environ["SHOWLAB_PIPE_FD"].split(","))
        hello = pipe.encode_frame(b'{"type": "hello"}')
        while True:
            os.write(write_fd, hello)
    """, Limits(wall_s=3.0))
    assert result.outcome is Outcome.TIMEOUT and "after 3 s of real time" in result.message
    assert time.monotonic() - t0 < 8.0
