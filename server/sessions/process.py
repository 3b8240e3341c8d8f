"""A live session's worker process: its :class:`~server.sessions.flight.Flight` behind a pipe,
talking to the script over the script's own WebSocket.

Each session's simulator steps in a process of its own, so sessions do not share the server
process's interpreter lock (30 sessions stepping in threads of one process queue every
message behind each other). Processes are forked from a ``forkserver`` that has imported
the simulator and run its kernels once (:data:`PRELOAD`), so a session's process starts with
its kernels loaded, and inherits none of the server's threads, sockets or database
connections. One process per session rather than a pool: a session is a long conversation,
its process holds only its engine, and ending it is a kill (nothing shared to clean).

Once the engine is built and the server has answered the script's ``OpenSession``, the server
hands the connection's socket to the process (:meth:`ShowProcess.converse`: the descriptor
over the pipe with ``SCM_RIGHTS``), which answers the script's requests on it itself
(:func:`server.sessions.conversation.converse`) and tells the server how the conversation
ended. The server's event loop is then out of every request's path.

The pipe carries, parent to child, one message at a time (``send_bytes``): :data:`SOCKET`
then the handed socket's unparsed bytes and the conversation's rules (pickled), followed by the
descriptor; or :data:`FRAME_NOW` alone (a watcher has just come: send the latest frame now, so
it sees the show's state at once even while the script is idle). Child to parent:
``("reply", ShowInfo)`` once the engine is built, ``("end", End)`` when the conversation
ends, ``("error", traceback text)`` if the simulator raised and, only while someone watches,
``("frame", (t_s, pos, vel, led, state))`` at the record rate (sampled once in the child,
fanned out by the session's hub in the parent). Shared values need no message: whether anyone
watches (:meth:`ShowProcess.watch` sets it; the child reads it at each recorded frame, so frames
start within one record period of show time even mid-request), the show time of the last
recorded frame (:attr:`ShowProcess.time_s`), the messages the script sent
(:attr:`ShowProcess.messages`) and the user's message-rate bucket (shared by all their
sessions' processes). The server's event loop reads the pipe itself (``loop.add_reader``) and
hands frames to the hub and the end to the waiting future. :meth:`ShowProcess.close` kills
the process and reaps it: nothing is left. A process that dies on its own fails the waiting
future with :class:`WorkerLost`, naming its exit code.
"""

from __future__ import annotations

import asyncio
import gc
import multiprocessing
import pickle
import socket
import threading
import traceback
from collections.abc import Callable
from multiprocessing import reduction
from multiprocessing.connection import Connection

from server.sessions.conversation import Conversation, End, Over, Rules, converse
from server.sessions.flight import Flight, FlightPlan
from server.sessions.limits import MessageRate

#: Prefix of every session's worker process name (tests look for them).
PREFIX = "showlab-session"
#: What the forkserver imports once, so each session's process starts with the simulator.
PRELOAD = ["server.sessions.warm"]
#: First byte of a parent-to-child message: the socket follows / send the latest frame now.
SOCKET, FRAME_NOW = b"s", b"f"
_context_lock = threading.Lock()
_context: multiprocessing.context.BaseContext | None = None


class WorkerLost(Exception):
    """The session's worker process stopped before the conversation's end."""


class FlightFailed(Exception):
    """The simulator raised in the worker process (its traceback is the message)."""


def worker_context() -> multiprocessing.context.BaseContext:
    """The ``forkserver`` context the workers (and what they share) are made with."""
    global _context
    with _context_lock:
        if _context is None:
            context = multiprocessing.get_context("forkserver")
            context.set_forkserver_preload(PRELOAD)
            _context = context
        return _context


def _serve(conn: Connection, plan: FlightPlan, watched, time_s, messages,
           rate: MessageRate) -> None:
    """The worker process: build the flight, wait for the script's socket, converse on it,
    say how it ended. Frames go to the parent only while ``watched.value``; ``time_s.value``
    follows every frame, ``messages.value`` every message."""
    talk: Conversation | None = None

    def on_frame(*frame) -> None:
        time_s.value = frame[0]
        if watched.value:
            conn.send(("frame", frame))
        if talk is not None:
            talk.check()  # the script went, or spoke out of turn, while this request steps

    try:
        flight = Flight(plan, on_frame)
        conn.send(("reply", flight.show()))
    except Exception:  # noqa: BLE001 - reported to the server, which logs it
        conn.send(("error", traceback.format_exc()))
        return
    # what exists now (the modules, the engine) lives as long as the process: keep the
    # garbage collector from walking it at every collection of the requests' objects
    gc.freeze()

    def send_latest() -> None:  # FRAME_NOW: a watcher has just come
        if flight.latest is not None:
            conn.send(("frame", flight.latest))

    def on_pipe() -> None:
        try:
            message = conn.recv_bytes()
        except (EOFError, OSError):
            raise Over(End("failed", "the server went")) from None
        if message[:1] == FRAME_NOW:
            send_latest()

    try:
        while (message := conn.recv_bytes())[:1] != SOCKET:
            send_latest()
        unparsed, rules = pickle.loads(message[1:])
        sock = socket.socket(fileno=reduction.recv_handle(conn))
    except (EOFError, OSError):
        return
    talk = Conversation(sock, unparsed, rules, conn.fileno(), on_pipe)
    try:
        end = converse(talk, flight, rate, _counter(messages))
        conn.send(("end", end))
    except OSError:  # the server went
        return
    except Exception:  # noqa: BLE001 - the session fails, the server logs it
        conn.send(("error", traceback.format_exc()))


def _counter(value) -> Callable[[], None]:
    def count() -> None:
        value.value += 1
    return count


class ShowProcess:
    """The server's handle on one session's worker process.

    Built off the event loop (starting the process waits for the forkserver), then
    attached to it (:meth:`attach`): from there on the loop reads the pipe itself (``add_reader``),
    so the end of the conversation and the frames wake the loop once, with no thread in
    between. :meth:`converse` and :meth:`attach` run on that loop; :meth:`watch` in any
    thread."""

    def __init__(self, session_id: str, plan: FlightPlan, on_frame: Callable[..., None],
                 rate: MessageRate) -> None:
        """Start the process. ``on_frame`` is called (on the loop) with each frame's fields;
        ``rate`` is the owner's message bucket (:meth:`MessageRate.shared`)."""
        context = worker_context()
        self._conn, child = context.Pipe()
        #: Whether anyone watches (1) or not (0); the child reads it at every frame.
        self._watched = context.RawValue("b", 0)
        self._time_s = context.RawValue("d", 0.0)
        self._messages = context.RawValue("q", 0)
        #: The socket handover (the event loop) and frame asks (a watcher's thread) share
        #: the pipe.
        self._send_lock = threading.Lock()
        self._process = context.Process(
            target=_serve, args=(child, plan, self._watched, self._time_s, self._messages, rate),
            name=f"{PREFIX}-{session_id}", daemon=True)
        self._process.start()
        child.close()
        self.pid = self._process.pid
        self._on_frame = on_frame
        self._loop: asyncio.AbstractEventLoop | None = None
        self._pending: asyncio.Future | None = None

    def attach(self) -> asyncio.Future:
        """Read the pipe on the running loop; the future resolves to the show's
        ``ShowInfo`` once the engine is built."""
        loop = self._loop = asyncio.get_running_loop()
        self._pending = loop.create_future()
        loop.add_reader(self._conn.fileno(), self._readable)
        return self._pending

    @property
    def time_s(self) -> float:
        """Show time of the last recorded frame, s (watched or not)."""
        return self._time_s.value

    @property
    def messages(self) -> int:
        """Messages the script has sent on the handed socket."""
        return self._messages.value

    def converse(self, fd: int, unparsed: bytes, rules: Rules) -> asyncio.Future:
        """Hand the script's socket (a copy of ``fd``, and the bytes read from it but not
        parsed) over; the future resolves to the conversation's
        :class:`~server.sessions.conversation.End`."""
        assert self._loop is not None, "attach() first"
        future = self._pending = self._loop.create_future()
        body = SOCKET + pickle.dumps((unparsed, rules))
        try:
            with self._send_lock:
                self._conn.send_bytes(body)
                reduction.send_handle(self._conn, fd, self.pid)
        except OSError:
            self._lost()
        return future

    def watch(self, watched: bool) -> None:
        """Start (and ask for the latest frame at once) or stop sending frames."""
        self._watched.value = watched
        if watched:
            self._send(FRAME_NOW)

    def detach(self) -> None:
        """Stop reading the pipe (on the loop, before :meth:`close`); a future still
        waiting fails with :class:`WorkerLost`."""
        self._stop_reading()
        future, self._pending = self._pending, None
        if future is not None and not future.done():
            future.set_exception(WorkerLost("the session ended while its show was flying"))

    def _stop_reading(self) -> None:
        if self._loop is not None and not self._conn.closed:
            self._loop.remove_reader(self._conn.fileno())

    def close(self) -> None:
        """Kill the process (a request still stepping stops at once), reap it, close the
        pipe. Blocks briefly: call it off the event loop, after :meth:`detach`."""
        if self._process.is_alive():
            self._process.kill()
        self._process.join()
        self._conn.close()

    def _send(self, message: bytes) -> bool:
        """Write one message to the child; False if its pipe is gone."""
        try:
            with self._send_lock:
                self._conn.send_bytes(message)
        except OSError:
            return False
        return True

    def _readable(self) -> None:
        """The pipe has data (on the loop): every whole message it holds, or its end."""
        conn = self._conn
        try:
            while conn.poll():
                kind, value = conn.recv()
                if kind == "frame":
                    self._on_frame(*value)
                    continue
                future, self._pending = self._pending, None
                if future is None or future.done():  # its waiter went (the session ends)
                    continue
                if kind == "error":
                    future.set_exception(FlightFailed(value))
                else:  # "reply" (the show, once built) or "end" (of the conversation)
                    future.set_result(value)
        except (EOFError, OSError):
            self._stop_reading()
            self._lost()

    def _lost(self) -> None:
        """The child's end of the pipe closed: once it is reaped (off the loop), fail the
        waiting future naming its exit code."""
        assert self._loop is not None
        reaped = self._loop.run_in_executor(None, self._process.join, 5.0)
        reaped.add_done_callback(lambda _: self._fail())

    def _fail(self) -> None:
        future, self._pending = self._pending, None
        if future is not None and not future.done():
            future.set_exception(WorkerLost(
                f"the session's simulator process stopped unexpectedly (exit code "
                f"{self._process.exitcode}); the session has ended"))
