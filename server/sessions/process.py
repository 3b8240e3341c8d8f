"""A live session's worker process: its :class:`~server.sessions.flight.Flight` behind a pipe.

Each session's simulator steps in a process of its own, so sessions do not share the server
process's interpreter lock (30 sessions stepping in threads of one process queue every
message behind each other). Processes are forked from a ``forkserver`` that has imported
the simulator and run its kernels once (:data:`PRELOAD`), so a session's process starts with
its kernels loaded, and inherits none of the server's threads, sockets or database
connections. One process per session rather than a pool: a session is a long conversation,
its process holds only its engine, and ending it is a kill (nothing shared to clean).

The pipe carries, parent to child, one message at a time (``send_bytes``): a request body
after the byte :data:`REQUEST`, or :data:`FRAME_NOW` alone (a watcher has just come: send the
latest frame now, so it sees the show's state at once even while the script is idle); child to
parent, one ``("reply", value)`` or ``("error", traceback text)`` per request and, only while
someone watches, ``("frame", (t_s, pos, vel, led, state))`` at the record rate (sampled once
in the child, fanned out by the session's hub in the parent). Two shared values need no
message: whether anyone watches (:meth:`ShowProcess.watch` sets it; the child reads it at each
recorded frame, so frames start within one record period of show time even mid-request), and
the show time of the last recorded frame (:attr:`ShowProcess.time_s`), written by the child at
every frame, watched or not. Nobody watching, a frame costs the child a float store, the
server nothing. A reader thread per session (``showlab-session-<id>``, blocked in ``recv``
without the interpreter lock) hands frames to the hub and replies to the waiting future.
:meth:`ShowProcess.close` kills the process, reaps it and joins the reader: nothing is left. A
process that dies on its own fails the waiting request with :class:`WorkerLost`, naming its
exit code.
"""

from __future__ import annotations

import multiprocessing
import threading
import traceback
from collections.abc import Callable
from concurrent.futures import Future
from multiprocessing.connection import Connection

from server.sessions.flight import Flight, FlightPlan

#: Prefix of every session's worker process and reader thread name (tests look for them).
PREFIX = "showlab-session"
#: What the forkserver imports once, so each session's process starts with the simulator.
PRELOAD = ["server.sessions.warm"]
#: First byte of a parent-to-child message: a request body follows / send the latest frame now.
REQUEST, FRAME_NOW = b"r", b"f"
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


def _serve(conn: Connection, plan: FlightPlan, watched, time_s) -> None:
    """The worker process: build the flight, answer requests until the pipe closes. Frames
    go to the parent only while ``watched.value``; ``time_s.value`` follows every frame."""
    def on_frame(*frame) -> None:
        time_s.value = frame[0]
        if watched.value:
            conn.send(("frame", frame))

    try:
        flight = Flight(plan, on_frame)
        conn.send(("reply", flight.show()))
    except Exception:  # noqa: BLE001 - reported to the server, which logs it
        conn.send(("error", traceback.format_exc()))
        return
    while True:
        try:
            message = conn.recv_bytes()
        except (EOFError, OSError):
            return
        if message[:1] == FRAME_NOW:
            if flight.latest is not None:
                conn.send(("frame", flight.latest))
            continue
        try:
            conn.send(("reply", flight.handle(message[1:])))
        except Exception:  # noqa: BLE001 - the session fails, the server logs it
            conn.send(("error", traceback.format_exc()))


class ShowProcess:
    """The server's handle on one session's worker process."""

    def __init__(self, session_id: str, plan: FlightPlan,
                 on_frame: Callable[..., None]) -> None:
        """Start the process; :attr:`started` resolves to the show's ``ShowInfo``.
        ``on_frame`` is called (in the reader thread) with each frame's fields."""
        context = _worker_context()
        self._conn, child = context.Pipe()
        #: Whether anyone watches (1) or not (0); the child reads it at every frame.
        self._watched = context.RawValue("b", 0)
        self._time_s = context.RawValue("d", 0.0)
        #: Requests (the event loop) and frame asks (a watcher's thread) share the pipe.
        self._send_lock = threading.Lock()
        self._process = context.Process(target=_serve,
                                        args=(child, plan, self._watched, self._time_s),
                                        name=f"{PREFIX}-{session_id}", daemon=True)
        self._process.start()
        child.close()
        self.pid = self._process.pid
        self._on_frame = on_frame
        #: Resolves to the show's ShowInfo once the engine is built.
        self.started: Future = self._running()
        self._pending: Future | None = self.started
        self._reader = threading.Thread(target=self._read, name=f"{PREFIX}-{session_id}",
                                        daemon=True)
        self._reader.start()

    @property
    def time_s(self) -> float:
        """Show time of the last recorded frame, s (watched or not)."""
        return self._time_s.value

    def request(self, body: bytes) -> Future:
        """Send one request; the future resolves to ``Flight.handle``'s result."""
        future = self._pending = self._running()
        if not self._send(REQUEST + body):
            self._fail(future)
        return future

    def watch(self, watched: bool) -> None:
        """Start (and ask for the latest frame at once) or stop sending frames."""
        self._watched.value = watched
        if watched:
            self._send(FRAME_NOW)

    def _send(self, message: bytes) -> bool:
        """Write one message to the child; False if its pipe is gone."""
        try:
            with self._send_lock:
                self._conn.send_bytes(message)
        except OSError:
            return False
        return True

    def close(self) -> None:
        """Kill the process (a request still stepping stops at once), reap it, join the
        reader. Blocks briefly: call it off the event loop."""
        if self._process.is_alive():
            self._process.kill()
        self._process.join()
        self._reader.join()
        self._conn.close()

    def _read(self) -> None:
        while True:
            try:
                kind, value = self._conn.recv()
            except (EOFError, OSError):
                break
            if kind == "frame":
                self._on_frame(*value)
                continue
            future, self._pending = self._pending, None
            if future is None:
                continue
            if kind == "reply":
                future.set_result(value)
            else:
                future.set_exception(FlightFailed(value))
        self._process.join(timeout=5.0)
        if self._pending is not None:
            self._fail(self._pending)

    def _fail(self, future: Future) -> None:
        if not future.done():
            future.set_exception(WorkerLost(
                f"the session's simulator process stopped unexpectedly (exit code "
                f"{self._process.exitcode}); the session has ended"))

    @staticmethod
    def _running() -> Future:
        """A future that cannot be cancelled (the reader resolves it whatever the waiter
        does)."""
        future: Future = Future()
        future.set_running_or_notify_cancel()
        return future
