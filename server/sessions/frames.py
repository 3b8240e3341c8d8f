"""Live frames of a session, sampled once and fanned out to any number of watchers.

The simulator's worker thread calls :meth:`FrameHub.publish` at the record rate (25 Hz of show
time): one copy of the sample, kept as the hub's latest frame, and at most one wake-up per
watching event loop. Nothing waits on a watcher: a watcher that reads slower than frames come
gets the newest one when it reads (``LiveFrame.index`` tells it how many it skipped), so a
slow or stuck watcher costs the simulator nothing, and neither do a hundred fast ones.

Frames cost something only while watched: the hub tells its ``on_watching`` callback when its
first subscription opens (True) and when its last one closes (False), and the session's worker
sends frames only in between (``server.sessions.process``). A subscription opened mid-show gets
the hub's latest frame at once, then the current one as soon as the worker has sent it.
"""

from __future__ import annotations

import asyncio
import threading
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LiveFrame:
    """One sample of the show. The arrays are the frame's own (read-only) copies."""

    #: Frames published before this one in the session (0, 1, 2, ...).
    index: int
    #: Show time, s.
    t_s: float
    pos: np.ndarray  # (N, 3) float32 m
    vel: np.ndarray  # (N, 3) float32 m/s
    led: np.ndarray  # (N, 3) uint8, the colour as shown (effects applied)
    state: np.ndarray  # (N,) uint8 planner.recording.DroneState


class FrameHub:
    """The latest frame of one session and who is watching it. Thread-safe."""

    def __init__(self, on_watching: Callable[[bool], None] | None = None) -> None:
        """``on_watching(True)`` when the first subscription opens, ``(False)`` when the last
        one closes (called under the hub's lock, so in order: it must not call the hub)."""
        self._cond = threading.Condition()
        self._latest: LiveFrame | None = None
        self._closed = False
        self._on_watching = on_watching
        #: Open subscriptions, blocking and async.
        self._open = 0
        #: Event loops with async subscribers, and those subscribers.
        self._loops: dict[asyncio.AbstractEventLoop, set[Subscription]] = {}

    @property
    def latest(self) -> LiveFrame | None:
        return self._latest

    @property
    def closed(self) -> bool:
        return self._closed

    def publish(self, t_s: float, pos: np.ndarray, vel: np.ndarray, led: np.ndarray,
                state: np.ndarray) -> LiveFrame:
        """Make a frame of the arrays (copied) the latest and wake every watcher."""
        arrays = [np.array(a, dtype=dt) for a, dt in ((pos, np.float32), (vel, np.float32),
                                                      (led, np.uint8), (state, np.uint8))]
        for a in arrays:
            a.flags.writeable = False
        with self._cond:
            index = 0 if self._latest is None else self._latest.index + 1
            frame = LiveFrame(index, float(t_s), *arrays)
            self._latest = frame
            self._cond.notify_all()
            loops = list(self._loops)
        self._wake(loops)
        return frame

    def close(self) -> None:
        """The session ended: every watcher's wait returns (None once it has the last frame)."""
        with self._cond:
            self._closed = True
            self._cond.notify_all()
            loops = list(self._loops)
        self._wake(loops)

    def subscribe(self) -> Subscription:
        """A new watcher; its first read returns the latest frame at once (if there is one)."""
        return Subscription(self)

    @property
    def watching(self) -> bool:
        """Whether any subscription is open."""
        return self._open > 0

    @property
    def subscribers(self) -> int:
        """Async watchers now (blocking ones are not registered: they cost nothing idle)."""
        with self._cond:
            return sum(len(s) for s in self._loops.values())

    # ------------------------------------------------------------- internals
    def _count(self, change: int) -> None:
        """A subscription opened (+1) or closed (-1); tell ``on_watching`` of 0 <-> 1."""
        with self._cond:
            before, self._open = self._open, self._open + change
            if self._on_watching is not None and (before == 0) != (self._open == 0):
                self._on_watching(self._open > 0)

    def _wake(self, loops: list[asyncio.AbstractEventLoop]) -> None:
        for loop in loops:
            try:
                loop.call_soon_threadsafe(self._wake_loop, loop)
            except RuntimeError:  # the loop was closed: its subscribers are gone
                with self._cond:
                    self._loops.pop(loop, None)

    def _wake_loop(self, loop: asyncio.AbstractEventLoop) -> None:
        with self._cond:
            subs = list(self._loops.get(loop, ()))
        for sub in subs:
            sub._event.set()

    def _register(self, sub: Subscription, loop: asyncio.AbstractEventLoop) -> None:
        with self._cond:
            self._loops.setdefault(loop, set()).add(sub)

    def _unregister(self, sub: Subscription) -> None:
        with self._cond:
            for loop, subs in list(self._loops.items()):
                subs.discard(sub)
                if not subs:
                    del self._loops[loop]


class Subscription:
    """One watcher's read position: :meth:`get` (a thread) or ``await`` :meth:`next`
    (asyncio) returns each time a frame newer than the one it returned last, or None when
    the session has ended (or ``get``'s timeout passed). :meth:`close` when done."""

    def __init__(self, hub: FrameHub) -> None:
        self._hub = hub
        self._seen = -1
        self._event = asyncio.Event()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._open = True
        hub._count(+1)

    def _take(self) -> LiveFrame | None:
        frame = self._hub._latest
        if frame is None or frame.index <= self._seen:
            return None
        self._seen = frame.index
        return frame

    def get(self, timeout: float | None = None) -> LiveFrame | None:
        """Block until a new frame (None: the session ended, or ``timeout`` seconds passed)."""
        hub = self._hub
        with hub._cond:
            hub._cond.wait_for(lambda: hub._closed or (
                hub._latest is not None and hub._latest.index > self._seen), timeout)
            return self._take()

    async def next(self) -> LiveFrame | None:
        """Wait in the running event loop for a new frame (None: the session ended)."""
        if self._loop is None:
            self._loop = asyncio.get_running_loop()
            self._hub._register(self, self._loop)
        while True:
            self._event.clear()
            frame = self._take()
            if frame is not None or self._hub.closed:
                return frame
            await self._event.wait()

    def close(self) -> None:
        """Stop watching (idempotent)."""
        self._hub._unregister(self)
        if self._open:
            self._open = False
            self._hub._count(-1)

    def __enter__(self) -> Subscription:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()
