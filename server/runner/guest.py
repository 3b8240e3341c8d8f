"""The bootstrap that runs *inside* the sandbox: ``python3 -I -S -B guest.py SCRIPT``.

It puts the folders named by ``SHOWLAB_GUEST_PATH`` (the read-only client_api/planner parent
and site-packages) on ``sys.path`` after the script's own (``-I -S`` gave it none), opens the
show over the pipe named by ``SHOWLAB_PIPE_FD``, runs the student's script as ``__main__`` and
reports how it ended (the student's traceback, limited to the script's own folder) as the
pipe's last message. Everything here is as untrusted as the script: the host believes none of
it except as the text shown to the student.

This file imports nothing from ``server`` (which is not inside the sandbox); under bubblewrap
the folders are mounted at the paths below.
"""

from __future__ import annotations

import os
import runpy
import sys
import traceback
from pathlib import Path

#: Where the sandbox mounts the project's client_api and planner packages, and site-packages.
LIB_DIR = "/opt/showlab/lib"
SITE_DIR = "/opt/showlab/site-packages"

_MESSAGE_CHARS = 2000


def _traceback_in(folder: Path, exc: BaseException) -> str:
    """``exc``'s traceback keeping only frames of files in ``folder`` (the student's)."""
    tb = traceback.TracebackException.from_exception(exc)
    tb.stack = traceback.StackSummary.from_list(
        [f for f in tb.stack if Path(f.filename).parent == folder])
    return "".join(tb.format())


def _install_seccomp(fd: int) -> None:
    """Install the host's seccomp program (``struct sock_filter`` records read from ``fd``) on
    this process and all it starts, before any line of the script runs (the fallback without
    namespaces; under bubblewrap, bwrap installs the same program)."""
    import ctypes

    program = b""
    while chunk := os.read(fd, 65536):
        program += chunk
    os.close(fd)

    class _Program(ctypes.Structure):
        _fields_ = [("len", ctypes.c_ushort), ("filter", ctypes.c_char_p)]

    libc = ctypes.CDLL(None, use_errno=True)
    fprog = _Program(len(program) // 8, program)
    pr_set_no_new_privs, pr_set_seccomp, seccomp_mode_filter = 38, 22, 2
    if (libc.prctl(pr_set_no_new_privs, 1, 0, 0, 0) != 0
            or libc.prctl(pr_set_seccomp, seccomp_mode_filter, ctypes.byref(fprog), 0, 0) != 0):
        raise OSError(ctypes.get_errno(), "the sandbox could not install its seccomp filter")


def run_as_main(script: Path, argv: list[str]) -> BaseException | None:
    """Run ``script`` as ``python script *argv`` would: as ``__main__``, ``sys.argv`` set and
    its folder first on ``sys.path`` (both restored after). None when it ran to its end or
    exited with status 0; else what ended it (a ``SystemExit`` with another status included).

    The one way a student's script is run: here in the sandbox, and by
    :func:`server.runner.inprocess.run_student_script` (``showlab run``)."""
    saved_argv, saved_path = sys.argv[:], sys.path[:]
    sys.argv = [str(script), *argv]
    sys.path.insert(0, str(script.parent))
    try:
        runpy.run_path(str(script), run_name="__main__")
    except SystemExit as exc:
        return None if exc.code in (None, 0) else exc
    except BaseException as exc:  # noqa: BLE001 - whatever the script raised is the student's
        return exc
    finally:
        sys.argv, sys.path[:] = saved_argv, saved_path
    return None


def exit_message(exc: SystemExit) -> str:
    """What the student reads for a non-zero ``sys.exit``."""
    return f"the script exited with status {exc.code}"


def main(argv: list[str]) -> int:
    if "SHOWLAB_SECCOMP_FD" in os.environ:
        _install_seccomp(int(os.environ.pop("SHOWLAB_SECCOMP_FD")))
    script = Path(argv[1]).resolve()
    sys.path[:0] = os.environ["SHOWLAB_GUEST_PATH"].split(":")
    from client_api.protocol import ScriptEnded
    from client_api.show import Show, use_show

    show = Show.from_env()
    transport = show.transport  # kept: the script may replace the show's
    use_show(show)
    sys.stdout.reconfigure(line_buffering=True)  # what it printed survives a kill at the timeout
    exc = run_as_main(script, argv[2:])
    if exc is None:
        ended = ScriptEnded(ok=True)
    elif isinstance(exc, SystemExit):
        ended = ScriptEnded(ok=False, error_type="SystemExit", message=exit_message(exc))
    else:
        ended = ScriptEnded(ok=False, error_type=type(exc).__name__,
                            message=str(exc)[:_MESSAGE_CHARS],
                            traceback_text=_traceback_in(script.parent, exc))
    sys.stdout.flush()
    transport.report_end(ended)
    return 0 if ended.ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
