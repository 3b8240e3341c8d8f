"""Run a student's script on a show, and report its failure as the student's, not ours.

:func:`fly_script` is what ``showlab run`` calls, and the reference flight a sandboxed run of
the same script and seed equals bit for bit (the benchmark's baseline). It runs the script
(as the sandbox's bootstrap does, :func:`server.runner.guest.run_as_main`) as
``__main__`` on a :class:`~client_api.show.Show` under a :class:`ScriptWatch` (wall-clock limit,
spin warning), lands the drones still flying when the script stopped early, and returns the
finished :class:`~planner.recording.Recording` with ``meta["script"]`` set.

The traceback shown keeps only the student's frames (the lines they wrote), never Showlab's,
the standard library's or an installed package's, and keeps every hint plain Python prints
(``Did you mean: 'goto'?``); syntax errors and missing imports are reported the same way.
"""

from __future__ import annotations

import io
import site
import sys
import sysconfig
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

import client_api
import planner
import server
from client_api.errors import ShowTimeLimitError
from client_api.show import Show, use_show
from planner.findings import Outcome, ScriptOutcome
from server.runner.guest import exit_message, run_as_main
from server.runner.watch import (
    DEFAULT_SPIN_WARNING_S,
    ScriptWatch,
    WallTimeLimitError,
    WatchedTransport,
)


def _folder(path: str) -> str:
    return str(Path(path).resolve()) + "/"


#: Source folders whose frames are not the student's: Showlab's, the standard library's and
#: every installed package's (pydantic, numpy, ...).
_NOT_STUDENT_ROOTS = tuple(sorted({
    *(_folder(package.__path__[0]) for package in (client_api, planner, server)),
    *(_folder(sysconfig.get_paths()[key]) for key in ("stdlib", "platstdlib", "purelib",
                                                       "platlib")),
    *(_folder(p) for p in site.getsitepackages()), _folder(site.getusersitepackages()),
}))
_PACKAGE_FOLDERS = ("/site-packages/", "/dist-packages/")  # installed packages anywhere

@dataclass
class ScriptEnd:
    """How the script ended: ``outcome``, the exception's type and text as ``message`` (None
    when ok), and the student-facing ``traceback_text``."""

    outcome: Outcome
    message: str | None = None
    traceback_text: str | None = None

    @property
    def ok(self) -> bool:
        return self.outcome is Outcome.OK

    def meta(self, name: str) -> dict:
        """What ``recording.meta["script"]`` holds (:class:`planner.findings.ScriptOutcome`)."""
        return ScriptOutcome(name, self.outcome, self.message).to_meta()


@dataclass
class ScriptRun:
    """A script flown on a show: how it ended and the show's finished recording."""

    outcome: ScriptEnd
    recording: object  # planner.recording.Recording (None where it stays on a server)


def fly_script(path: Path, show: Show, *, argv: list[str] | None = None,
               wall_limit_s: float | None = None,
               spin_warning_s: float | None = DEFAULT_SPIN_WARNING_S,
               stderr: TextIO | None = None) -> ScriptRun:
    """Run the script at ``path`` on ``show`` and finish the show.

    ``wall_limit_s``: wall-clock seconds after which the script is stopped (outcome
    ``timeout``); ``spin_warning_s``: wall-clock seconds without a show call before a message
    on ``stderr`` names the line the script is on (None: no message). When the script did not
    end ``ok`` the show lands every drone still flying (an ``auto_land`` event) before it ends.
    ``recording.meta["script"]`` is :meth:`ScriptEnd.meta`.
    """
    watch = ScriptWatch(_is_students_frame, wall_limit_s=wall_limit_s,
                        spin_warning_s=spin_warning_s, stderr=stderr)
    transport = show.transport
    show.transport = WatchedTransport(transport, watch)
    use_show(show)
    try:
        with watch:
            outcome = run_student_script(path, argv)
    finally:
        use_show(None)
        show.transport = transport
    recording = show.finish(land_reason=None if outcome.ok else outcome.outcome.value)
    if recording is not None:
        recording.meta["script"] = outcome.meta(path.name)
    return ScriptRun(outcome, recording)


def run_student_script(path: Path, argv: list[str] | None = None) -> ScriptEnd:
    """Execute ``path`` as ``python path`` would (:func:`server.runner.guest.run_as_main`,
    the sandbox's own way) and say how it ended, for the student."""
    exc = run_as_main(path.resolve(), argv or [])
    if exc is None:
        return ScriptEnd(Outcome.OK)
    if isinstance(exc, SystemExit):
        return ScriptEnd(Outcome.ERROR, f"SystemExit: {exit_message(exc)}",
                         f"SystemExit: {exc.code}\n")
    hint = interpreter_hint(exc)
    return ScriptEnd(_outcome_of(exc), f"{type(exc).__name__}: {exc}{hint}",
                     student_traceback(exc, hint))


def _outcome_of(exc: BaseException) -> Outcome:
    if isinstance(exc, ShowTimeLimitError):
        return Outcome.TIME_LIMIT
    if isinstance(exc, WallTimeLimitError):
        return Outcome.TIMEOUT
    return Outcome.ERROR


def _is_showlab_frame(filename: str) -> bool:
    """Not the student's: Showlab, the standard library, an installed package, importlib."""
    if filename.startswith("<frozen"):  # importlib's bootstrap
        return True
    if filename.startswith("<"):
        return False  # code the student compiled themselves
    resolved = str(Path(filename).resolve())
    return resolved.startswith(_NOT_STUDENT_ROOTS) or any(
        part in resolved for part in _PACKAGE_FOLDERS)


def _is_students_frame(filename: str) -> bool:
    return not _is_showlab_frame(filename)


def interpreter_hint(exc: BaseException) -> str:
    """The hint Python adds when it prints ``exc`` (``". Did you mean: 'goto'?"``), or "".

    Python 3.11 computes it only while printing an uncaught exception (in C, from the
    exception's ``name``/``obj`` and its traceback's last frame), not in ``traceback``; so
    this asks the interpreter's own printer and takes the hint from its last message line.
    """
    if not isinstance(exc, AttributeError | NameError):
        return ""
    only = traceback.format_exception_only(type(exc), exc)[-1].rstrip("\n")
    printed, saved = io.StringIO(), sys.stderr
    sys.stderr = printed
    try:
        sys.__excepthook__(type(exc), exc, exc.__traceback__)
    finally:
        sys.stderr = saved
    text = printed.getvalue()
    at = text.rfind(only + ". Did you mean: ")
    if at < 0:
        return ""  # no hint (or this Python's traceback module has put it in ``only``)
    return text[at + len(only):].split("\n", 1)[0]


def student_traceback(exc: BaseException, hint: str = "") -> str:
    """The traceback of ``exc`` limited to the student's own frames, ending with ``hint``."""
    tb = traceback.TracebackException.from_exception(exc)
    tb.stack = traceback.StackSummary.from_list(
        [f for f in tb.stack if not _is_showlab_frame(f.filename)])
    lines = list(tb.format())
    only = traceback.format_exception_only(type(exc), exc)[-1]
    last = max((i for i, line in enumerate(lines) if line == only), default=None)
    if hint and last is not None:  # the message line of ``exc`` itself, after any chain
        lines[last] = only.rstrip("\n") + hint + "\n"
    return "".join(lines)
