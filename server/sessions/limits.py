"""The course server's limits on live sessions, from :class:`server.settings.Settings`.

Checked when a session opens (concurrent sessions and drones in live sessions, per user and
per server; the show's length) and on every message (the user's message rate, over all their
sessions). A refusal names the limit, its value and its setting, so a student knows what to
change and an instructor what to raise.
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Protocol


class SessionLimitReached(Exception):
    """A limit refuses the session or the message; ``str()`` says which and its value."""


class _Live(Protocol):
    owner_id: int
    n_drones: int


@dataclass(frozen=True)
class LiveLimits:
    max_sessions: int
    max_sessions_per_user: int
    max_drones: int
    max_drones_per_user: int
    max_show_s: float
    max_messages_per_s: float
    idle_timeout_s: float

    @classmethod
    def from_settings(cls, settings) -> LiveLimits:
        return cls(settings.live_max_sessions, settings.live_max_sessions_per_user,
                   settings.live_max_drones, settings.live_max_drones_per_user,
                   settings.live_max_show_s, settings.live_max_messages_per_s,
                   settings.live_idle_timeout_s)

    def check_open(self, live: Iterable[_Live], owner_id: int, n_drones: int,
                   time_limit_s: float) -> None:
        """SessionLimitReached if a new session of ``n_drones`` for ``owner_id`` over
        ``time_limit_s`` of show time would break a limit, given the ``live`` sessions."""
        live = list(live)
        mine = [s for s in live if s.owner_id == owner_id]
        if time_limit_s > self.max_show_s:
            _refuse(f"the show's time limit of {time_limit_s:g} s is longer than the server's "
                    f"limit of {self.max_show_s:g} s per live show", "live_max_show_s")
        if len(mine) >= self.max_sessions_per_user:
            _refuse(f"you already have {len(mine)} live session(s), the limit per user is "
                    f"{self.max_sessions_per_user}; end one first", "live_max_sessions_per_user")
        if len(live) >= self.max_sessions:
            _refuse(f"the server already runs {len(live)} live sessions, its limit is "
                    f"{self.max_sessions}; try again later", "live_max_sessions")
        flying = sum(s.n_drones for s in mine)
        if flying + n_drones > self.max_drones_per_user:
            _refuse(f"{n_drones} drones with the {flying} in your live sessions make more than "
                    f"the limit of {self.max_drones_per_user} drones per user",
                    "live_max_drones_per_user")
        total = sum(s.n_drones for s in live)
        if total + n_drones > self.max_drones:
            _refuse(f"{n_drones} drones with the {total} in the server's live sessions make "
                    f"more than its limit of {self.max_drones} drones; try again later",
                    "live_max_drones")


def _refuse(message: str, setting: str) -> None:
    raise SessionLimitReached(f"{message} (setting SHOWLAB_{setting.upper()})")


class MessageRate:
    """A token bucket: ``rate`` messages per second on average, bursts of up to one second's
    worth. Made with :meth:`shared`, its state lives in shared memory, so the worker processes
    of one user's sessions draw from the one bucket. Shared, it is updated without a lock (a
    lock shared with the forkserver's processes would be a named semaphore, which a server
    stopped by a signal leaves to the resource tracker to clean up, with a warning): two of
    the user's sessions counting a message at the same instant may both read the same state,
    which lets at most one message more through per such race. Not shared, it is for one
    thread."""

    def __init__(self, rate: float, clock=time.monotonic, state=None) -> None:
        """``state``: a two-slot float array (tokens, when last counted, s) to keep the
        bucket in (a new one if None)."""
        self.rate = rate
        self._clock = clock
        self._state = [rate, clock()] if state is None else state

    @classmethod
    def shared(cls, rate: float, context) -> MessageRate:
        """A bucket in shared memory of the multiprocessing ``context`` (pass it to the
        processes when they start)."""
        return cls(rate, state=context.RawArray("d", [rate, time.monotonic()]))

    def take(self) -> None:
        """Count one message; SessionLimitReached when the rate is exceeded."""
        state = self._state
        now = self._clock()
        tokens = min(self.rate, state[0] + (now - state[1]) * self.rate)
        state[1] = now
        if tokens >= 1.0:
            state[0] = tokens - 1.0
            return
        state[0] = tokens
        _refuse(f"more than {self.rate:g} messages per second over your live sessions; "
                "slow the script's polling loop down (sleep between reads)",
                "live_max_messages_per_s")
