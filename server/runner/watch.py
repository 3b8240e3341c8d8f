"""Watch a student script from a second thread: its wall-clock limit and spins without a call.

Show time moves only when the script calls the show, so a loop that never calls it runs for
ever without output. :class:`ScriptWatch` is told of every call through :class:`WatchedTransport`
and, from a daemon thread,

* prints one message on stderr naming the script's ``file:line`` (read with
  ``sys._current_frames()``) when the script has made no call for ``spin_warning_s`` of wall
  time, and again only after a new call;
* stops the script when it has run ``wall_limit_s`` of wall time, by raising
  :class:`WallTimeLimitError` in it: at once when it is in its own code (an asynchronous
  exception, delivered at its next bytecode), else when the call it is in returns.

The exception is never raised inside the simulator: the thread injects it only while it
holds the lock every call holds, and only when the script's innermost frame is the student's.
A blocking system call in the script (``time.sleep``) ends before the exception is delivered.
"""

from __future__ import annotations

import ctypes
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TextIO

from client_api.transports.base import Transport

#: Default wall-clock seconds without a show call before the spin message.
DEFAULT_SPIN_WARNING_S = 10.0


class WallTimeLimitError(BaseException):
    """The script ran past its wall-clock limit. A ``BaseException``, so a student's
    ``except Exception`` does not swallow it. Raised without arguments (as the watch thread
    raises it), it says ``message``."""

    message = "the script ran past its wall-clock limit and was stopped"

    def __init__(self, *args: object) -> None:
        super().__init__(*(args or (self.message,)))


class ScriptWatch:
    """Wall-clock limit and spin warning for the script running on the thread that made it.

    ``is_students(filename)`` tells the student's frames from the rest; ``stderr`` gets the
    spin message. Use as a context manager around the script's run.
    """

    def __init__(self, is_students: Callable[[str], bool], *, wall_limit_s: float | None = None,
                 spin_warning_s: float | None = DEFAULT_SPIN_WARNING_S,
                 stderr: TextIO | None = None) -> None:
        for name, value in (("wall limit", wall_limit_s), ("spin warning", spin_warning_s)):
            if value is not None and not value > 0:
                raise ValueError(f"the {name} must be a positive number of seconds, got {value!r}")
        self.wall_limit_s = wall_limit_s
        self.spin_warning_s = spin_warning_s
        self._is_students = is_students
        self._stderr = stderr
        self._lock = threading.Lock()  # held during every show call, and while injecting
        self._thread_id = threading.get_ident()
        self._stop = threading.Event()
        self._started = self._last_call = time.monotonic()
        self._calls = 0
        self._warned_at_call = -1
        self._watcher: threading.Thread | None = None
        # what the watch thread raises in the script: a bare class, so it carries its message
        self._error = type(WallTimeLimitError.__name__, (WallTimeLimitError,),
                           {"message": self.limit_message(), "__module__": __name__})

    # ----------------------------------------------------------- script side
    @contextmanager
    def call(self) -> Iterator[None]:
        """Wrap one show call: the watch knows the script is busy in it, and a passed wall
        limit is raised when the call returns (or before it starts)."""
        self._raise_if_expired()
        with self._lock:
            self._calls += 1
            try:
                yield
            finally:
                self._last_call = time.monotonic()
        self._raise_if_expired()

    @property
    def expired(self) -> bool:
        """The wall-clock limit has passed."""
        return (self.wall_limit_s is not None
                and time.monotonic() - self._started >= self.wall_limit_s)

    def _raise_if_expired(self) -> None:
        if self.expired:
            raise self._error

    def limit_message(self) -> str:
        return (f"the script ran for more than {self.wall_limit_s or 0:g} s of wall-clock time "
                "and was stopped (raise the limit with --wall-limit)")

    def __enter__(self) -> ScriptWatch:
        self._started = self._last_call = time.monotonic()
        if self.wall_limit_s is not None or self.spin_warning_s is not None:
            self._watcher = threading.Thread(target=self._watch, name="showlab-script-watch",
                                             daemon=True)
            self._watcher.start()
        return self

    def __exit__(self, *exc: object) -> None:
        with self._lock:
            self._stop.set()
        if self._watcher is not None:
            self._watcher.join()

    # ---------------------------------------------------------- watcher side
    def _watch(self) -> None:
        limits = [s for s in (self.wall_limit_s, self.spin_warning_s) if s is not None]
        tick_s = min(0.25, min(limits) / 4)
        while not self._stop.wait(tick_s):
            with self._lock:  # the script is not inside a show call while this is held
                if self._stop.is_set():
                    return
                now = time.monotonic()
                if self.expired:
                    self._interrupt()
                elif (self.spin_warning_s is not None and self._warned_at_call != self._calls
                      and now - self._last_call >= self.spin_warning_s):
                    self._warn_spin(now - self._last_call)

    def _students_frame(self):
        """The innermost frame of the student's code on the script's thread, or None."""
        frame = sys._current_frames().get(self._thread_id)
        while frame is not None and not self._is_students(frame.f_code.co_filename):
            frame = frame.f_back
        return frame

    def _interrupt(self) -> None:
        frame = sys._current_frames().get(self._thread_id)
        if frame is not None and self._is_students(frame.f_code.co_filename):
            ctypes.pythonapi.PyThreadState_SetAsyncExc(
                ctypes.c_ulong(self._thread_id), ctypes.py_object(self._error))

    def _warn_spin(self, idle_s: float) -> None:
        frame = self._students_frame()
        if frame is None:
            return  # not in the student's code (importing, say): nothing to point at
        self._warned_at_call = self._calls
        where = f"{frame.f_code.co_filename}:{frame.f_lineno}"
        print(f"showlab: your script has run for {idle_s:.0f} s of wall-clock time without "
              f"calling the show; it is at {where} (in {frame.f_code.co_name}). Show time "
              "moves only when the script calls the show: a loop that waits for something "
              "should call sleep(0.1) (or read telemetry) each time round.",
              file=self._stderr or sys.stderr, flush=True)


class WatchedTransport(Transport):
    """A transport whose calls that can move show time (or queue a command) are made through
    :meth:`ScriptWatch.call`; looks at the clock or a command's status are not calls."""

    def __init__(self, inner: Transport, watch: ScriptWatch) -> None:
        self.inner = inner
        self.n_drones = inner.n_drones
        self._watch = watch

    def __getattr__(self, name: str):
        if name == "inner":  # not set yet (a copy being made): no endless recursion
            raise AttributeError(name)
        return getattr(self.inner, name)  # what a transport has beyond the interface (engine)

    @property
    def time_s(self) -> float:
        return self.inner.time_s

    @property
    def home_positions(self):
        return self.inner.home_positions

    def submit(self, command):
        with self._watch.call():
            return self.inner.submit(command)

    def status(self, seq):
        return self.inner.status(seq)  # a look at the ground station: show time stays put

    def wait_finished(self, seqs, timeout_s):
        with self._watch.call():
            return self.inner.wait_finished(seqs, timeout_s)

    def sleep(self, seconds):
        with self._watch.call():
            return self.inner.sleep(seconds)

    def telemetry(self, drone):
        with self._watch.call():
            return self.inner.telemetry(drone)

    def poll(self, seq):
        with self._watch.call():
            return self.inner.poll(seq)

    def sense(self, drone, radius_m):
        return self.inner.sense(drone, radius_m)  # on-board data: show time stays put

    def set_velocity(self, drone, velocity_mps):
        with self._watch.call():
            return self.inner.set_velocity(drone, velocity_mps)

    def set_onboard(self, drone, period_s):
        with self._watch.call():
            return self.inner.set_onboard(drone, period_s)

    def finish(self, land_reason=None):
        return self.inner.finish(land_reason)
