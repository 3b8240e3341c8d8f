"""Run a student's script as ``__main__`` and report its failure as the student's, not ours.

The traceback shown keeps only the student's frames (the line they wrote that failed), never
Showlab's internals; syntax errors and missing imports are reported the same way.
"""

from __future__ import annotations

import runpy
import sys
import sysconfig
import traceback
from dataclasses import dataclass
from pathlib import Path

import client_api
import planner
import server

#: Source folders whose frames are not the student's: Showlab's and the standard library's.
_NOT_STUDENT_ROOTS = tuple(
    str(Path(package.__path__[0]).resolve()) + "/" for package in (client_api, planner, server)
) + (str(Path(sysconfig.get_paths()["stdlib"]).resolve()) + "/",)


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
    if filename.startswith("<frozen"):  # importlib's bootstrap
        return True
    return not filename.startswith("<") and str(Path(filename).resolve()).startswith(
        _NOT_STUDENT_ROOTS)


def student_traceback(exc: BaseException) -> str:
    """The traceback of ``exc`` limited to the student's own frames."""
    tb = traceback.TracebackException.from_exception(exc)
    tb.stack = traceback.StackSummary.from_list(
        [f for f in tb.stack if not _is_showlab_frame(f.filename)])
    return "".join(tb.format())
