"""A live session's worker process: its :class:`~server.sessions.flight.Flight` behind a pipe.

Each session's simulator steps in a process of its own, so sessions do not share the server
process's interpreter lock (30 sessions stepping in threads of one process queue every
message behind each other). Processes are forked from a ``forkserver`` that has imported
the simulator once (:data:`PRELOAD`), so a session starts in milliseconds with its kernels
loaded, and nothing of the server's threads, sockets or database connections is inherited.

The pipe carries, parent to child, one request body at a time (``send_bytes``); child to
parent, ``("frame", (t_s, pos, vel, led, state))`` at the record rate (sampled once in the
child, fanned out by the session's hub in the parent) and one ``("reply", value)`` or
``("error", traceback text)`` per request. The event loop reads the pipe itself
(``add_reader``: no thread per session, no hop through one): frames go to the hub, the reply
to the waiting future. :meth:`ShowProcess.close` stops reading and :meth:`ShowProcess.reap`
kills the process and reaps it: nothing is left. A process that dies on its own fails the
waiting request with :class:`WorkerLost`, naming its exit code.
"""

from __future__ import annotations

import asyncio
import multiprocessing
import threading
import traceback
from collections.abc import Callable
from multiprocessing.connection import Connection

from server.sessions.flight import Flight, FlightPlan

#: Prefix of every session's worker process name.
PREFIX = "showlab-session"
#: What the forkserver imports once, so each session's process starts with the simulator.
PRELOAD = ["server.sessions.warm"]
_context_lock = threading.Lock()
_context: multiprocessing.context.BaseContext | None = None


class WorkerLost(Exception):
    """The session's worker process stopped before answering."""


class FlightFailed(Exception):
    """The simulator raised in the worker process (its traceback is the message)."""


def _worker_context() -> multiprocessing.context.BaseContext:
    global _context
    with _context_lock:
        if _context is None:
            context = multiprocessing.get_context("forkserver")
            context.set_forkserver_preload(PRELOAD)
            _context = context
        return _context


def _serve(conn: Connection, plan: FlightPlan) -> None:
    """The worker process: build the flight, answer requests until the pipe closes."""
    def on_frame(*frame) -> None:
        conn.send(("frame", frame))

    try:
        flight = Flight(plan, on_frame)
        conn.send(("reply", flight.show()))
    except Exception:  # noqa: BLE001 - reported to the server, which logs it
        conn.send(("error", traceback.format_exc()))
        return
    while True:
        try:
            body = conn.recv_bytes()
        except (EOFError, OSError):
            return
        try:
            conn.send(("reply", flight.handle(body)))
        except Exception:  # noqa: BLE001 - the session fails, the server logs it
            conn.send(("error", traceback.format_exc()))


class ShowProcess:
    """The server's handle on one session's worker process (made on the event loop)."""

    def __init__(self, session_id: str, plan: FlightPlan,
                 on_frame: Callable[..., None]) -> None:
        """Start the process; :attr:`started` resolves to the show's ``ShowInfo``.
        ``on_frame`` is called (on the event loop) with each frame's fields."""
        context = _worker_context()
        self._conn, child = context.Pipe()
        self._process = context.Process(target=_serve, args=(child, plan),
                                        name=f"{PREFIX}-{session_id}", daemon=True)
        self._process.start()
        child.close()
        self.pid = self._process.pid
        self._on_frame = on_frame
        self._loop = asyncio.get_running_loop()
        #: Resolves to the show's ShowInfo once the engine is built.
        self.started: asyncio.Future = self._loop.create_future()
        self._pending: asyncio.Future | None = self.started
        self._loop.add_reader(self._conn.fileno(), self._readable)
        self._reading, self._closed = True, False

    def request(self, body: bytes) -> asyncio.Future:
        """Send one request; the future resolves to ``Flight.handle``'s result."""
        future = self._pending = self._loop.create_future()
        try:
            self._conn.send_bytes(body)
        except OSError:
            self._lost()
        return future

    @property
    def closed(self) -> bool:
        return self._closed

    def close(self) -> None:
        """Stop reading the pipe (call it on the event loop), then :meth:`reap`."""
        self._closed = True
        self._stop_reading()

    def reap(self) -> None:
        """Kill the process (a request still stepping stops at once) and reap it. Blocks
        briefly: call it off the event loop, after :meth:`close`."""
        if self._process.is_alive():
            self._process.kill()
        self._process.join()
        self._conn.close()

    def _readable(self) -> None:
        """Everything the worker has sent so far: frames to the hub, the reply to its
        waiter."""
        try:
            while self._reading and self._conn.poll():
                kind, value = self._conn.recv()
                if kind == "frame":
                    self._on_frame(*value)
                    continue
                future, self._pending = self._pending, None
                if future is None or future.done():
                    continue
                if kind == "reply":
                    future.set_result(value)
                else:
                    future.set_exception(FlightFailed(value))
        except (EOFError, OSError):
            self._lost()

    def _lost(self) -> None:
        """The pipe closed: the process has gone."""
        self._stop_reading()
        self._process.join(timeout=5.0)
        future, self._pending = self._pending, None
        if future is not None and not future.done():
            future.set_exception(WorkerLost(
                f"the session's simulator process stopped unexpectedly (exit code "
                f"{self._process.exitcode}); the session has ended"))

    def _stop_reading(self) -> None:
        if self._reading:
            self._reading = False
            self._loop.remove_reader(self._conn.fileno())
