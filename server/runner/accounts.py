"""The unprivileged accounts sandboxed scripts run as when the host is root: one per live run.

RLIMIT_NPROC counts every process of a uid, so runs sharing an account would share the limit
and a fork bomb in one would starve the others. As root each run therefore claims an account of
its own — ``showlab-sandbox`` (slot 0), ``showlab-sandbox-1``, ... up to :data:`MAX_SLOTS` —
exclusively, by an ``flock`` on a root-only lock file (so neither threads nor worker processes
on one machine ever share one), and on release every process still running under that uid is
killed (``kill -KILL -1`` run as the account). That also ends children that escaped a run with
``setsid()`` where namespaces are not available. Accounts are created on first use
(``useradd --system``). Not as root, there is one uid — our own — and no claim.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import pwd
import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path

#: The first sandbox account; slot k > 0 is ``showlab-sandbox-k``.
SANDBOX_USER = "showlab-sandbox"
#: How many runs may hold an account at once on one machine.
MAX_SLOTS = 64
#: Where the slots' lock files live (root-only).
LOCK_DIR = Path("/run/showlab-sandbox")


class SandboxUnavailable(RuntimeError):
    """The sandbox asked for cannot start on this machine (the message says what to do)."""


def account_name(slot: int) -> str:
    return SANDBOX_USER if slot == 0 else f"{SANDBOX_USER}-{slot}"


def ensure_sandbox_user(slot: int = 0) -> pwd.struct_passwd:
    """The account of ``slot``, created (``useradd --system``, no home, no shell) if missing."""
    name = account_name(slot)
    with contextlib.suppress(KeyError):
        return pwd.getpwnam(name)
    if os.geteuid() != 0:
        raise SandboxUnavailable(f"the account {name!r} is missing and only root can create "
                                 f"it: sudo useradd --system {name}")
    useradd = shutil.which("useradd") or "/usr/sbin/useradd"
    subprocess.run([useradd, "--system", "--no-create-home", "--shell", "/usr/sbin/nologin",
                    name], check=True, capture_output=True)
    return pwd.getpwnam(name)


@contextlib.contextmanager
def claim_account() -> Iterator[pwd.struct_passwd | None]:
    """An account no other run holds (None when we are not root); its processes die after."""
    if os.geteuid() != 0:
        yield None
        return
    LOCK_DIR.mkdir(mode=0o700, parents=True, exist_ok=True)
    if LOCK_DIR.stat().st_uid != 0 or LOCK_DIR.stat().st_mode & 0o022:
        raise SandboxUnavailable(f"{LOCK_DIR} must be root's and writable by root only")
    for slot in range(MAX_SLOTS):
        fd = os.open(LOCK_DIR / f"slot-{slot}.lock", os.O_CREAT | os.O_RDWR | os.O_CLOEXEC,
                     0o600)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            continue
        try:
            account = ensure_sandbox_user(slot)
            try:
                yield account
            finally:
                kill_all_processes_of(account)
        finally:
            os.close(fd)  # releases the claim
        return
    raise SandboxUnavailable(f"all {MAX_SLOTS} sandbox accounts are in use by other runs")


def kill_all_processes_of(account: pwd.struct_passwd) -> None:
    """SIGKILL every process running as ``account`` (run as it: it can signal only its own)."""
    subprocess.run([shutil.which("kill") or "/usr/bin/kill", "-KILL", "-1"],
                   capture_output=True, env={}, cwd="/", **popen_credentials(account))


def popen_credentials(account: pwd.struct_passwd | None) -> dict:
    """Popen arguments that drop to ``account`` (uid, gid and no supplementary groups)."""
    if account is None:
        return {}
    return {"user": account.pw_uid, "group": account.pw_gid, "extra_groups": []}
