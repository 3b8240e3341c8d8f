"""Start one untrusted script in a sandbox: bubblewrap namespaces, rlimits, its own account.

The command is ``prlimit`` (memory, CPU, file size, open files, processes) → ``bwrap`` (every
namespace, no capabilities, no new user namespaces, a new session, dies with its parent, a
cleared environment, a size-bounded tmpfs ``/tmp`` holding the working folder, and read-only
only ``/usr``, the project's ``client_api`` and ``planner`` (their compiled copy,
:mod:`server.runner.guestlib`) and the venv's site-packages) →
``python3 -I -S -B guest.py script.py``. When the host runs as root the whole chain runs as an
unprivileged account of the run's own (:mod:`server.runner.accounts`; root's uid would keep
root-owned files readable and ignore RLIMIT_NPROC). The script's only channel out is the
inherited pipe.

Both modes apply the seccomp filter of :mod:`server.runner.seccomp` (``bwrap --seccomp``, or
the bootstrap's ``prctl``). Where the machine forbids bubblewrap's namespaces (some Docker
set-ups), ``auto`` falls back to the account + rlimits + seccomp + a new session + a cleared
environment, and logs what that leaves open (the visible file system, the disk beyond one
file's size).
See docs/runner.md.
"""

from __future__ import annotations

import contextlib
import functools
import json
import logging
import os
import select
import shutil
import signal
import subprocess
import sys
import sysconfig
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from server.runner import guest, seccomp
from server.runner.accounts import SandboxUnavailable, claim_account, popen_credentials
from server.runner.guestlib import PACKAGES, guest_library

__all__ = ["Isolation", "Limits", "Sandbox", "SandboxStartError", "SandboxUnavailable",
           "bubblewrap_problem", "guest_python", "isolation_of", "resolve_mode", "start"]

log = logging.getLogger(__name__)

Mode = Literal["auto", "bubblewrap", "rlimits", "none"]

_JOB_DIR = "/tmp/job"
_GUEST_PATH = "/opt/showlab/guest.py"
_BWRAP_NAMESPACES = (
    "--die-with-parent", "--new-session", "--unshare-all", "--unshare-user",
    "--uid", "65534", "--gid", "65534", "--disable-userns", "--cap-drop", "ALL",
)
_BWRAP_SYSTEM = (
    "--ro-bind", "/usr", "/usr", "--symlink", "usr/bin", "/bin", "--symlink", "usr/lib", "/lib",
    "--symlink", "usr/lib64", "/lib64", "--symlink", "usr/sbin", "/sbin",
    "--proc", "/proc", "--dev", "/dev",
)
#: Numerical libraries start one thread per core unless told; threads count as processes.
_THREAD_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
               "NUMBA_NUM_THREADS": "1"}


@dataclass(frozen=True)
class Limits:
    """What one run may use. Sizes in bytes, times in seconds."""

    #: Real time for the whole run (the engine's work included); then the sandbox is killed.
    wall_s: float = 60.0
    #: CPU seconds per process (RLIMIT_CPU; the wall clock is the real cap).
    cpu_s: int = 60
    #: Address space per process (RLIMIT_AS). numpy + pydantic need about 300 MB of it.
    memory_bytes: int = 1 << 30
    #: Largest file the script may write (RLIMIT_FSIZE).
    file_bytes: int = 16 << 20
    #: Open file descriptors per process (RLIMIT_NOFILE).
    open_files: int = 64
    #: Processes and threads of the sandbox account (RLIMIT_NPROC; shared by concurrent runs).
    processes: int = 64
    #: Size of the tmpfs ``/tmp`` holding the working folder (bubblewrap mode).
    tmpfs_bytes: int = 64 << 20
    #: stdout and stderr are each kept up to this many bytes; the rest is counted and dropped.
    output_bytes: int = 64 << 10


@dataclass(frozen=True)
class Isolation:
    """What a run was actually held to: the mode and the protections in force and not."""

    mode: str
    enforced: tuple[str, ...]
    not_enforced: tuple[str, ...] = ()

    def describe(self) -> str:
        text = f"{self.mode}: " + ", ".join(self.enforced)
        if self.not_enforced:
            text += "; NOT enforced: " + ", ".join(self.not_enforced)
        return text


_RLIMITS = ("rlimits on memory, CPU, file size, open files and processes",
            "wall-clock timeout", "cleared environment", "new session")
_DETACHED = "children that detach with setsid() ended with the run's own account"
_BUBBLEWRAP = (
    "every namespace (user, pid, net, ipc, uts, cgroup, mount)", "no capabilities",
    "no new user namespaces", "only /usr, client_api, planner and site-packages visible "
    "(read-only)", "size-bounded tmpfs /tmp", "killing the namespace ends every process",
    *_RLIMITS)
_NO_NAMESPACES = ("file-system isolation (world-readable files are readable)",
                  "bounded disk use (per file only)")
_SECCOMP = ("seccomp (socket, ptrace, io_uring, bpf, keyctl, mount and namespace calls fail "
            "with EPERM)")


def isolation_of(mode: str, as_root: bool, filtered: bool) -> Isolation:
    """What ``mode`` enforces; without namespaces the network is closed only by the seccomp
    filter (``filtered``: x86-64) and detached children end only as root."""
    if mode == "none":
        return Isolation("none", ("wall-clock timeout",),
                         ("any isolation: trusted scripts and the benchmark's baseline only",))
    enforced, missing = list(_BUBBLEWRAP if mode == "bubblewrap" else _RLIMITS), []
    (enforced if filtered else missing).append(_SECCOMP)
    if mode == "rlimits":
        (enforced if filtered else missing).append("no network (socket() denied)")
        (enforced if as_root else missing).append(_DETACHED)
        missing += _NO_NAMESPACES
    return Isolation(mode, tuple(enforced), tuple(missing))


class SandboxStartError(RuntimeError):
    """The sandbox failed before the script could start (no fault of the script's): retry."""


# ------------------------------------------------------------------ set-up and probing
def guest_python() -> str:
    """The interpreter run inside: the system's ``/usr/bin/python3.X`` of our minor version
    (the one in /usr is the one the sandbox can see; site-packages is built for ``3.X``)."""
    path = f"/usr/bin/python{sys.version_info.major}.{sys.version_info.minor}"
    if not os.access(path, os.X_OK):
        raise SandboxUnavailable(
            f"the sandbox runs scripts with {path}, which is missing: install it "
            f"(apt-get install python{sys.version_info.major}.{sys.version_info.minor})")
    return path


@functools.cache
def bubblewrap_problem() -> str | None:
    """None if bubblewrap's namespaces work here (checked once per process), else why not."""
    bwrap = shutil.which("bwrap")
    if bwrap is None:
        return "bubblewrap is not installed (apt-get install -y bubblewrap)"
    try:
        with claim_account() as account:
            done = subprocess.run(
                [bwrap, *_BWRAP_NAMESPACES, *_BWRAP_SYSTEM, "--", "/usr/bin/true"],
                capture_output=True, text=True, timeout=10, env={}, cwd="/",
                **popen_credentials(account))
    except (OSError, subprocess.SubprocessError, SandboxUnavailable) as exc:
        return f"bubblewrap could not start: {exc}"
    if done.returncode != 0:
        return f"bubblewrap's namespaces are not allowed here: {done.stderr.strip()}"
    return None


def resolve_mode(mode: Mode) -> str:
    """``auto`` becomes ``bubblewrap`` where it works, else ``rlimits`` (logged as a warning)."""
    if mode in ("auto", "bubblewrap"):
        problem = bubblewrap_problem()
        if problem is None:
            return "bubblewrap"
        if mode == "bubblewrap":
            raise SandboxUnavailable(problem)
        log.warning("sandbox: %s; falling back to %s", problem,
                    isolation_of("rlimits", os.geteuid() == 0,
                                 seccomp.program() is not None).describe())
        return "rlimits"
    return mode


# ------------------------------------------------------------------ the running sandbox
@dataclass
class Sandbox:
    """A started sandbox: its process, the host's ends of the pipe and of stdout/stderr."""

    process: subprocess.Popen
    pidfd: int
    requests_fd: int
    replies_fd: int
    isolation: Isolation
    #: A pidfd of the pid namespace's first process (bubblewrap mode): it exits only once
    #: every process in the namespace is gone.
    namespace_pidfd: int | None = None

    def kill(self) -> None:
        """SIGKILL the sandbox: in bubblewrap mode that ends its whole pid namespace."""
        for pidfd in (self.pidfd, self.namespace_pidfd):
            if pidfd is not None:
                with contextlib.suppress(ProcessLookupError, OSError):
                    signal.pidfd_send_signal(pidfd, signal.SIGKILL)
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(self.process.pid, signal.SIGKILL)

    def wait_gone(self, timeout_s: float = 10.0) -> None:
        """Block until the namespace's processes have all exited (not only bwrap)."""
        self.process.wait()
        if self.namespace_pidfd is not None:
            select.select([self.namespace_pidfd], [], [], timeout_s)


@dataclass(frozen=True)
class _Launch:
    """How to start the chain: argv, working folder, extra fds it inherits, its environment."""

    argv: list[str]
    cwd: str
    fds: tuple[int, ...]
    env: dict[str, str]
    #: The read end of bwrap's ``--info-fd`` (its JSON names the namespace's first pid).
    info_fd: int | None = None


@contextlib.contextmanager
def start(script_text: str, limits: Limits, mode: Mode = "auto") -> Iterator[Sandbox]:
    """Start ``script_text`` in a sandbox; on leaving, kill it and release everything."""
    resolved = resolve_mode(mode)
    with contextlib.ExitStack() as stack:
        account = stack.enter_context(claim_account()) if resolved != "none" else None
        fds = _Fds()
        stack.callback(fds.close_all)
        req_r, req_w = fds.pipe()   # script -> host
        rep_r, rep_w = fds.pipe()   # host -> script
        env = {"PATH": "/usr/bin:/bin", "SHOWLAB_PIPE_FD": f"{rep_r},{req_w}", **_THREAD_ENV}
        program = seccomp.program() if resolved != "none" else None
        filter_fd = _memfd(fds, "seccomp", program) if program is not None else None
        launch = (_bubblewrap(fds, script_text, limits, env, filter_fd)
                  if resolved == "bubblewrap"
                  else _plain(stack, script_text, limits, env, account, resolved, filter_fd))
        process = subprocess.Popen(
            launch.argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
            stderr=subprocess.PIPE, pass_fds=(rep_r, req_w, *launch.fds), env=launch.env,
            cwd=launch.cwd, start_new_session=True, **popen_credentials(account))
        fds.close(req_w, rep_r, *launch.fds)  # the child has its copies
        sandbox = Sandbox(process, fds.keep(os.pidfd_open(process.pid)), req_r, rep_w,
                          isolation_of(resolved, account is not None, program is not None))
        if launch.info_fd is not None:
            sandbox.namespace_pidfd = _namespace_pidfd(launch.info_fd)
            if sandbox.namespace_pidfd is not None:
                fds.keep(sandbox.namespace_pidfd)
        try:
            yield sandbox
        finally:
            sandbox.kill()
            sandbox.wait_gone()
            process.stdout.close()
            process.stderr.close()


class _Fds:
    """The file descriptors one start() opened; each is closed exactly once (a number closed
    twice could by then be another thread's file)."""

    def __init__(self) -> None:
        self._open: set[int] = set()

    def keep(self, fd: int) -> int:
        self._open.add(fd)
        return fd

    def pipe(self) -> tuple[int, int]:
        r, w = os.pipe()
        return self.keep(r), self.keep(w)

    def close(self, *fds: int) -> None:
        for fd in fds:
            self._open.remove(fd)
            os.close(fd)

    def close_all(self) -> None:
        self.close(*list(self._open))


def _namespace_pidfd(info_fd: int, timeout_s: float = 10.0) -> int | None:
    """A pidfd of the process bwrap reports on ``info_fd``; None if bwrap failed first."""
    data = b""
    while select.select([info_fd], [], [], timeout_s)[0]:
        chunk = os.read(info_fd, 4096)
        if not chunk:
            break
        data += chunk
    try:
        return os.pidfd_open(json.loads(data)["child-pid"])
    except (ValueError, KeyError, OSError):
        return None


def _memfd(fds: _Fds, name: str, data: str | bytes) -> int:
    """An in-memory file holding ``data`` (text as UTF-8), positioned at its start."""
    fd = fds.keep(os.memfd_create(name, 0))
    os.write(fd, data.encode() if isinstance(data, str) else data)
    os.lseek(fd, 0, os.SEEK_SET)
    return fd


def _prlimit(limits: Limits) -> list[str]:
    return [shutil.which("prlimit") or "/usr/bin/prlimit", f"--as={limits.memory_bytes}",
            f"--cpu={limits.cpu_s}", f"--fsize={limits.file_bytes}",
            f"--nofile={limits.open_files}", f"--nproc={limits.processes}", "--core=0", "--"]


def _python(guest_path: str, script: str) -> list[str]:
    return [guest_python(), "-I", "-S", "-B", guest_path, script]


def _bubblewrap(fds: _Fds, script_text: str, limits: Limits, env: dict[str, str],
                filter_fd: int | None) -> _Launch:
    """prlimit → bwrap → python; the script and the bootstrap are copied in from memfds."""
    script_fd = _memfd(fds, "script.py", script_text)
    guest_fd = _memfd(fds, "guest.py", Path(guest.__file__).read_text())
    info_r, info_w = fds.pipe()
    library = guest_library()
    env = {**env, "HOME": _JOB_DIR, "SHOWLAB_GUEST_PATH": f"{guest.LIB_DIR}:{guest.SITE_DIR}"}
    argv = [*_prlimit(limits), shutil.which("bwrap") or "bwrap", *_BWRAP_NAMESPACES,
            *_BWRAP_SYSTEM, "--info-fd", str(info_w),
            "--size", str(limits.tmpfs_bytes), "--tmpfs", "/tmp", "--dir", _JOB_DIR,
            "--file", str(script_fd), f"{_JOB_DIR}/script.py",
            "--ro-bind-data", str(guest_fd), _GUEST_PATH,
            "--ro-bind", sysconfig.get_paths()["purelib"], guest.SITE_DIR]
    for name in PACKAGES:
        argv += ["--ro-bind", str(library / name), f"{guest.LIB_DIR}/{name}"]
    if filter_fd is not None:
        argv += ["--seccomp", str(filter_fd)]
    argv += ["--chdir", _JOB_DIR, "--clearenv"]
    for key, value in env.items():
        argv += ["--setenv", key, value]
    argv += ["--", *_python(_GUEST_PATH, f"{_JOB_DIR}/script.py")]
    inherited = (script_fd, guest_fd, info_w) + ((filter_fd,) if filter_fd is not None else ())
    return _Launch(argv, "/", inherited, {}, info_r)


def _plain(stack: contextlib.ExitStack, script_text: str, limits: Limits, env: dict[str, str],
           account, mode: str, filter_fd: int | None) -> _Launch:
    """No namespaces: a temporary folder of the account's own; rlimits unless ``none``; the
    bootstrap installs the seccomp filter from ``filter_fd`` itself."""
    job = Path(tempfile.mkdtemp(prefix="showlab-job-"))
    stack.callback(shutil.rmtree, job, ignore_errors=True)
    (job / "script.py").write_text(script_text)
    if account is not None:
        for path in (job, job / "script.py"):
            os.chown(path, account.pw_uid, account.pw_gid)
    env = {**env, "HOME": str(job),
           "SHOWLAB_GUEST_PATH": f"{guest_library()}:{sysconfig.get_paths()['purelib']}"}
    if filter_fd is not None:
        env["SHOWLAB_SECCOMP_FD"] = str(filter_fd)
    prefix = _prlimit(limits) if mode == "rlimits" else []
    return _Launch([*prefix, *_python(guest.__file__, str(job / "script.py"))], str(job),
                   (filter_fd,) if filter_fd is not None else (), env)
