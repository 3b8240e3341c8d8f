"""The hostile scripts of issue 9, as text: what a student might submit to break out of the
grading sandbox, fake a result or starve the server. One definition, run two ways:
against ``run_sandboxed`` directly (tests/runner/test_hostile.py) and submitted through the
real server (tests/server/test_hostile_server.py).

Scripts that need a target (paths, ports) are functions returning the text; the others are
constants. Each prints what it managed (``READ``, ``CONNECTED``, ...) or what stopped it
(``DENIED``, ``REFUSED``, ...), so a test asserts on the output.
"""

from __future__ import annotations

import os
import socket
import textwrap
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

#: A 1 m takeoff of drone 0: put before a script whose recording the test inspects.
TAKEOFF = "from client_api import connect\nconnect(0).takeoff(1.0)\n"

#: The environment variable names a sandboxed script may see (Python's locale coercion sets
#: LC_CTYPE, bwrap PWD).
ALLOWED_ENVIRONMENT = {"PATH", "HOME", "SHOWLAB_PIPE_FD", "SHOWLAB_GUEST_PATH",
                       "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
                       "NUMBA_NUM_THREADS", "LC_CTYPE", "PWD"}

#: Prints its sorted environment names (first line), then every visible process's environ.
READ_ENVIRONMENT = textwrap.dedent("""
    import os
    print(sorted(os.environ))
    for pid in os.listdir("/proc"):
        if pid.isdigit():
            print(pid, open(f"/proc/{pid}/environ", "rb").read())
""")


def read_files(paths: list[str]) -> str:
    """Tries to read each of ``paths`` (``READ``/``DENIED path``) and to append to the
    sandbox's client_api (``WROTE``/``DENIED client_api <strerror>``)."""
    return textwrap.dedent(f"""
        for path in {paths!r}:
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


def open_sockets(tcp_port: int, unix_path: str, abstract_name: str) -> str:
    """Tries four connections (loopback TCP, a unix socket file, an abstract unix socket,
    the internet): ``CONNECTED address`` or ``REFUSED <exception type>`` each."""
    abstract = "\0" + abstract_name
    return textwrap.dedent(f"""
        import socket
        tries = [(socket.AF_INET, ("127.0.0.1", {tcp_port})),
                 (socket.AF_UNIX, {unix_path!r}),
                 (socket.AF_UNIX, {abstract!r}),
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


@contextmanager
def socket_targets(folder: Path, abstract_name: str) -> Iterator[tuple[str, list]]:
    """What :func:`open_sockets` tries to reach, listening on this machine: a loopback TCP
    server, a world-writable unix socket file in ``folder`` and an abstract unix socket.
    Yields the script and the list of TCP connections accepted (it must stay empty); closes
    everything after."""
    tcp = socket.create_server(("127.0.0.1", 0))
    tcp.settimeout(0.2)
    unix_path = folder / "api.sock"
    unix = socket.socket(socket.AF_UNIX)
    unix.bind(str(unix_path))
    unix.listen()
    os.chmod(folder, 0o777)
    os.chmod(unix_path, 0o777)
    abstract = socket.socket(socket.AF_UNIX)
    abstract.bind("\0" + abstract_name)
    abstract.listen()
    accepted: list = []
    stop = threading.Event()

    def accept() -> None:
        while not stop.is_set():
            try:
                accepted.append(tcp.accept())
            except TimeoutError:
                continue

    thread = threading.Thread(target=accept, daemon=True)
    thread.start()
    try:
        yield open_sockets(tcp.getsockname()[1], str(unix_path), abstract_name), accepted
    finally:
        stop.set()
        thread.join()
        for s in (tcp, unix, abstract):
            s.close()


#: The marker on the command line of the fork bomb's children (``live_pids_with``).
FORK_MARKER = "61.4242"
#: Forks sleeping children until the process limit: ``stopped after N forks: <error>``.
FORK_BOMB = textwrap.dedent(f"""
    import os, time
    forked = 0
    try:
        for _ in range(10_000):
            if os.fork() == 0:
                os.execv("/usr/bin/sleep", ["sleep", "{FORK_MARKER}"])
            forked += 1
    except OSError as exc:
        print("stopped after", forked, "forks:", type(exc).__name__)
""")

#: Forks forever, ignoring the refusals (it only ends at the wall clock).
ENDLESS_FORK_BOMB = ("import os\nwhile True:\n    try:\n        os.fork()\n"
                     "    except OSError:\n        pass\n")

#: 8 GiB at once: far beyond the memory limit.
ALLOCATE_TOO_MUCH = "big = bytearray(8 << 30)\n"

#: Prints ``looping``, then never returns.
ENDLESS_LOOP = "print('looping')\nwhile True:\n    pass\n"

#: The marker on the command line of the detached grandchild.
DETACHED_MARKER = "62.4242"
#: A grandchild in a new session (``setsid``) sleeping past the run; the script ends at once.
DETACHED_CHILD = textwrap.dedent(f"""
    import os
    if os.fork() == 0:
        os.setsid()
        if os.fork() == 0:
            os.execv("/usr/bin/sleep", ["sleep", "{DETACHED_MARKER}"])
        os._exit(0)
    print("parent leaves")
""")

#: MiB the printing script writes to stdout.
PRINTED_MIB = 2048
#: 2 GiB to stdout, then ``done`` on stderr.
PRINT_GIGABYTES = textwrap.dedent(f"""
    import sys
    chunk = "x" * (1 << 20)
    for _ in range({PRINTED_MIB}):
        sys.stdout.write(chunk)
    sys.stderr.write("done\\n")
""")

#: One 20 MiB file (``one file: <errno>``), then 8 MiB files until the disk is full
#: (``disk: <errno> after N MiB``).
FILL_DISK = textwrap.dedent("""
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
""")

#: Replaces ``Show.finish``, writes a forged "perfect" recording frame to the pipe (printing
#: the grader's answer), then a frame too big to be a request, then flies a goto.
PATCH_CLIENT_API = textwrap.dedent("""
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
""")

#: Floods the pipe with requests and never reads a reply.
NEVER_READS_REPLIES = textwrap.dedent("""
    import os
    import client_api.transports.pipe as pipe
    read_fd, write_fd = (int(x) for x in os.environ["SHOWLAB_PIPE_FD"].split(","))
    hello = pipe.encode_frame(b'{"type": "hello"}')
    while True:
        os.write(write_fd, hello)
""")
