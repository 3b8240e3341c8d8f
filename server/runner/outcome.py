"""How a sandboxed run ended, decided by the host from what it saw, in words a student can use.

Precedence: the wall-clock ``timeout``; a message down the pipe that is not a request frame
(the host ends the run for it: ``error``); a kill by a resource limit (CPU → ``timeout``, file
size or other signals → ``error``); the show's own ``time_limit`` (simulated seconds);
``error`` when the script raised, exited non-zero or broke the pipe's protocol; else ``ok``.
The script's own report (:class:`client_api.protocol.ScriptEnded`) only supplies the
traceback text: a script that claims success still gets the outcome the host observed.
"""

from __future__ import annotations

import signal
from dataclasses import dataclass

from client_api.protocol import ScriptEnded
from planner.findings import Outcome
from server.runner.sandbox import Limits

#: The script's own text (message, traceback) is kept up to this many characters.
TEXT_CHARS = 20_000


@dataclass(frozen=True)
class Verdict:
    outcome: Outcome
    #: One or two sentences for the student.
    message: str
    #: The student's traceback (their own frames only), when the script raised.
    traceback_text: str | None = None


def decide(*, limits: Limits, timed_out: bool, returncode: int | None,
           ended: ScriptEnded | None, violation: str | None, time_limit_s: float,
           time_limit_reached: bool) -> Verdict:
    """The outcome of one run; ``returncode`` as Popen gives it (negative: killed by signal)."""
    if timed_out:
        return Verdict(Outcome.TIMEOUT, (
            f"your script was stopped after {limits.wall_s:g} s of real time: look for an "
            "endless loop, or a wait that never ends"))
    if violation is not None:  # the host killed it for that
        return Verdict(Outcome.ERROR, violation)
    killed = _killed_by(returncode, reported=ended is not None)
    if killed == signal.SIGXCPU:
        return Verdict(Outcome.TIMEOUT, (
            f"your script used more than {limits.cpu_s} s of CPU time and was stopped: look "
            "for an endless loop or very heavy computation"))
    if killed is not None:
        return Verdict(Outcome.ERROR, (
            f"your script was killed by signal {killed.name}"
            + (f" (it wrote a file over {limits.file_bytes} bytes)"
               if killed == signal.SIGXFSZ else "")))
    if time_limit_reached:
        return Verdict(Outcome.TIME_LIMIT, (
            f"the show reached its time limit of {time_limit_s:g} s of simulated time; the "
            "script was cut off there (end the script sooner, or fly faster)"),
            _clip(ended.traceback_text) if ended is not None and not ended.ok else None)
    if ended is not None and not ended.ok:
        return Verdict(Outcome.ERROR, _clip(_error_message(ended, limits)),
                       _clip(ended.traceback_text))
    if returncode not in (0, None):
        return Verdict(Outcome.ERROR, (
            f"your script stopped with exit status {returncode} before it finished "
            "(see its output)"))
    return Verdict(Outcome.OK, "the script ran to its end")


def _killed_by(returncode: int | None, reported: bool) -> signal.Signals | None:
    """The signal that ended the process: Popen's negative code, or bwrap's 128 + N (only for
    a script that did not report its end: ``sys.exit(130)`` is not a signal)."""
    if returncode is None:
        return None
    number = (-returncode if returncode < 0
              else returncode - 128 if returncode > 128 and not reported else None)
    try:
        return signal.Signals(number) if number else None
    except ValueError:
        return None


def _clip(text: str | None) -> str | None:
    """The script's text bounded (it comes from the untrusted side)."""
    if text is None or len(text) <= TEXT_CHARS:
        return text
    return text[:TEXT_CHARS] + f" [... {len(text) - TEXT_CHARS} more characters cut]"


def _error_message(ended: ScriptEnded, limits: Limits) -> str:
    if ended.error_type == "MemoryError":
        return (f"your script ran out of memory: it may use {limits.memory_bytes >> 20} MiB of "
                "address space")
    text = f"your script stopped with {ended.error_type}"
    return f"{text}: {ended.message}" if ended.message else text
