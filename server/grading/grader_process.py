"""A grading worker's own process: each run's sandboxed flight, scoring and artefacts, graded
off the course server's interpreter lock.

Why: the embedded queue grades in threads of the process that also serves the API. A run's
host side (the engine stepping, the pipe's JSON, the report) is Python holding the GIL, so the
grading threads and the API share one core, and each of a run's ~200 pipe round trips waits for
the lock while another thread computes. One process per worker thread gives each run's host
side a core of its own (docs/runner.md, "Cost of one graded run").

Invariants:

- **One process per worker thread**, started by that thread at its first run with ``spawn``
  (a fresh interpreter: none of the server's threads, locks or database connections), which
  loads the simulator's kernels before it takes a run. Runs reach it one at a time.
- **The database stays in the server.** The process gets a run's inputs (the loaded
  assignment, scenario, script, data folder, run id, sandbox mode) and returns the run's
  columns (:func:`server.grading.queue.grade_run`); artefacts are written by the process.
- **It dies with its thread** (``PR_SET_PDEATHSIG``), and its sandbox with it (bwrap's
  ``--die-with-parent``): a killed server leaves no grader finishing a run behind.
- **A process that dies mid-run** (a crash, the kernel's OOM killer) fails that run with a
  reason a student can read; the next run starts a new process.
"""

from __future__ import annotations

import ctypes
import logging
import multiprocessing
import os
import signal
from multiprocessing.connection import Connection
from pathlib import Path

from server.db.models import RunStatus
from server.grading.loader import LoadedAssignment
from server.runner.sandbox import Mode

log = logging.getLogger("showlab.queue")
_PR_SET_PDEATHSIG = 1
#: How long :meth:`GraderProcess.close` waits for an idle process to leave by itself.
_CLOSE_TIMEOUT_S = 10.0
GRADER_DIED = ("the server's grading process stopped while grading this run (not your "
               "script's fault); your instructor has been told")


class GraderProcess:
    """The process one worker thread grades in. :meth:`grade` from that thread only."""

    def __init__(self) -> None:
        self._process: multiprocessing.process.BaseProcess | None = None
        self._conn: Connection | None = None

    @property
    def pid(self) -> int | None:
        """The running process's id (None before the first run or after it died)."""
        return self._process.pid if self._process is not None else None

    def grade(self, loaded: LoadedAssignment, scenario: str, script: str, name: str,
              data_dir: Path, run_id: int, mode: Mode) -> dict[str, object]:
        """The run's columns as :func:`server.grading.queue.grade_run` returns them, graded
        in the process (started first if there is none)."""
        if self._process is None:
            self._start()
        assert self._conn is not None
        try:
            self._conn.send((loaded, scenario, script, name, data_dir, run_id, mode))
            return self._conn.recv()
        except (EOFError, OSError):
            code = self._reap()
            log.error("run %d: the grading process died while grading it (exit %s)",
                      run_id, code)
            return {"status": RunStatus.FAILED, "failure_reason": GRADER_DIED}

    def close(self) -> None:
        """Ask an idle process to leave, and end it if it does not within a few seconds."""
        if self._process is None:
            return
        assert self._conn is not None
        try:
            self._conn.send(None)
        except OSError:
            pass
        self._process.join(_CLOSE_TIMEOUT_S)
        if self._process.is_alive():
            self._process.kill()
        self._reap()

    def _start(self) -> None:
        context = multiprocessing.get_context("spawn")
        parent, child = context.Pipe()
        process = context.Process(target=serve, args=(child,), name="showlab-grader",
                                  daemon=True)
        process.start()
        child.close()
        self._process, self._conn = process, parent

    def _reap(self) -> int | None:
        assert self._process is not None and self._conn is not None
        self._process.join()
        code = self._process.exitcode
        self._conn.close()
        self._process = self._conn = None
        return code


def _die_with_parent() -> None:
    """SIGKILL this process when the thread that started it ends (Linux); at once if the
    server is already gone."""
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) != 0:
        raise OSError(ctypes.get_errno(), "prctl(PR_SET_PDEATHSIG) failed")
    parent = multiprocessing.parent_process()
    if parent is not None and os.getppid() != parent.pid:
        os._exit(1)


def serve(conn: Connection) -> None:
    """The process's loop: one run's inputs in, its columns out, until ``None`` or EOF."""
    _die_with_parent()
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the server's to handle
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    from server.grading.queue import grade_run
    from server.sim.kernels.__main__ import warm_up

    warm_up()
    while True:
        try:
            job = conn.recv()
        except EOFError:
            return
        if job is None:
            return
        conn.send(grade_run(*job))
