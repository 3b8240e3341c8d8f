"""Run a student's script as ``__main__`` and report its failure as the student's, not ours.

The traceback shown keeps only the student's frames (the line they wrote that failed), never
Showlab's internals; syntax errors and missing imports are reported the same way.
"""

from __future__ import annotations

import runpy
import sys
import traceback
from dataclasses import dataclass
from pathlib import Path

import client_api
import planner
import server

#: Source folders whose frames are Showlab's, not the student's.
_SHOWLAB_ROOTS = tuple(
    str(Path(package.__file__).resolve().parent) for package in (client_api, planner, server))
_RUNNER_FILES = (runpy.__file__,)


@dataclass
class ScriptOutcome:
    """How the script ended: ``ok``, or the exception type name and a student-facing traceback."""

    ok: bool
    error_type: str | None = None
    message: str | None = None
    traceback_text: str | None = None


def run_student_script(path: Path, argv: list[str] | None = None) -> ScriptOutcome:
    """Execute ``path`` as ``python path`` would (its folder first on sys.path)."""
    path = path.resolve()
    saved_argv, saved_path = sys.argv[:], sys.path[:]
    sys.argv = [str(path), *(argv or [])]
    sys.path.insert(0, str(path.parent))
    try:
        runpy.run_path(str(path), run_name="__main__")
    except SystemExit as exc:
        if exc.code in (None, 0):
            return ScriptOutcome(ok=True)
        return ScriptOutcome(False, "SystemExit", f"the script exited with status {exc.code}",
                             f"SystemExit: {exc.code}\n")
    except BaseException as exc:  # noqa: BLE001 - whatever the student's code raised is reported
        return ScriptOutcome(False, type(exc).__name__, str(exc), student_traceback(exc))
    finally:
        sys.argv, sys.path[:] = saved_argv, saved_path
    return ScriptOutcome(ok=True)


def _is_showlab_frame(filename: str) -> bool:
    resolved = str(Path(filename).resolve()) if not filename.startswith("<") else filename
    return (resolved.startswith(_SHOWLAB_ROOTS) or filename in _RUNNER_FILES
            or "importlib" in filename or filename.startswith("<frozen"))


def student_traceback(exc: BaseException) -> str:
    """The traceback of ``exc`` limited to the student's own frames."""
    tb = traceback.TracebackException.from_exception(exc)
    tb.stack = traceback.StackSummary.from_list(
        [f for f in tb.stack if not _is_showlab_frame(f.filename)])
    return "".join(tb.format())
