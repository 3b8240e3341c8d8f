"""A script flown on a course server from the environment (``Show.from_env`` with
``SHOWLAB_SERVER`` set), without the simulator: the show's own ``SHOWLAB_*`` settings are
passed through for the server to read exactly as the embedded simulator does, and when the
script's process exits the server is told how the script ended and the show is finished,
as the grader's sandbox does."""

from __future__ import annotations

import atexit
import math
import os
import sys
import traceback
from typing import TYPE_CHECKING, Any

from client_api.errors import TransportError
from client_api.protocol import ScriptEnded

if TYPE_CHECKING:
    from client_api.show import Show

#: The simulator's variables, forwarded as they are (``OpenSession.environment``).
SIMULATOR_VARIABLES = ("SHOWLAB_DRONES", "SHOWLAB_SEED", "SHOWLAB_FIDELITY", "SHOWLAB_LOSS",
                       "SHOWLAB_LATENCY_MS", "SHOWLAB_TIME_LIMIT")
_TRUE, _FALSE = ("1", "true", "yes", "on"), ("", "0", "false", "no", "off")


def remote_arguments(environ: dict[str, str]) -> dict[str, Any]:
    """``Show.remote``'s arguments from ``SHOWLAB_SERVER``, ``SHOWLAB_TOKEN``,
    ``SHOWLAB_ASSIGNMENT`` (an id), ``SHOWLAB_SCENARIO``, ``SHOWLAB_SPEED`` (show seconds per
    wall second, 0 = as fast as possible), ``SHOWLAB_KEEP`` (1/0) and the simulator's
    variables. A malformed value is a TransportError naming the variable."""
    token = environ.get("SHOWLAB_TOKEN", "").strip()
    if not token:
        raise TransportError(
            f"SHOWLAB_SERVER is set to {environ['SHOWLAB_SERVER']!r} but SHOWLAB_TOKEN is not: "
            "make an API token on the course server (POST /api/v1/tokens) and set "
            "SHOWLAB_TOKEN to its secret, or unset SHOWLAB_SERVER to fly on the embedded "
            "simulator")
    keep = environ.get("SHOWLAB_KEEP", "").strip().lower()
    if keep not in _TRUE + _FALSE:
        raise TransportError(f"SHOWLAB_KEEP={environ['SHOWLAB_KEEP']!r} is not valid: "
                             "expected 1 or 0")
    speed = _number(environ, "SHOWLAB_SPEED", float, "a speed factor >= 0 (0: as fast as "
                    "possible)")
    return {"url": environ["SHOWLAB_SERVER"], "token": token,
            "assignment": _number(environ, "SHOWLAB_ASSIGNMENT", int, "an assignment id"),
            "scenario": environ.get("SHOWLAB_SCENARIO") or None,
            "speed": 1.0 if speed is None else speed,
            "keep": keep in _TRUE,
            "script": os.path.basename(sys.argv[0]) or "script.py",
            "environment": {k: environ[k] for k in SIMULATOR_VARIABLES if k in environ}}


def _number(environ: dict[str, str], name: str, parse: type, what: str):
    """The variable parsed, None when unset; a TransportError naming it when malformed or
    negative or not finite."""
    raw = environ.get(name, "").strip()
    if not raw:
        return None
    try:
        value = parse(raw)
    except ValueError:
        value = None
    if value is None or not 0 <= value < math.inf:
        raise TransportError(f"{name}={raw!r} is not valid: expected {what}")
    return value


def finish_at_exit(show: Show) -> Show:
    """At exit, report how the script ended (its uncaught exception, if any) and finish
    ``show``; a connection already gone is only printed."""
    raised: list[BaseException] = []
    previous = sys.excepthook

    def hook(kind, value, tb) -> None:
        raised.append(value)
        previous(kind, value, tb)

    def at_exit() -> None:
        if show.finished:  # the script finished it itself
            return
        exc = raised[0] if raised else None
        ended = ScriptEnded(ok=True) if exc is None else ScriptEnded(
            ok=False, error_type=type(exc).__name__, message=str(exc),
            traceback_text="".join(traceback.format_exception(exc)))
        try:
            show.transport.report_end(ended)
            show.finish()
        except TransportError as error:
            print(f"showlab: {error}", file=sys.stderr)

    sys.excepthook = hook
    atexit.register(at_exit)
    return show
