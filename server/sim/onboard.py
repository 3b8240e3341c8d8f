"""When each drone's on-board controller runs: a period per drone and the next due time.

A controller registered at ``t`` with period ``p`` is due at ``t + p, t + 2p, ...``; the
engine runs it at the end of the first physics step at or after each due time (so with a
period that is a multiple of the physics step, exactly then). A tick that the clock has
already passed by a whole period is not repeated: the next one is a period after the run.
"""

from __future__ import annotations

import math

import numpy as np

_EPS_S = 1e-9


class OnboardSchedule:
    """Periods (N,) s (inf: no controller) and due times (N,) s of the fleet's controllers."""

    def __init__(self, n: int) -> None:
        self.period_s = np.full(n, np.inf)
        self.due_s = np.full(n, np.inf)
        #: the earliest due time (inf: nothing registered)
        self.next_s = math.inf

    def register(self, drone: int, period_s: float | None, t_s: float) -> None:
        """Run ``drone``'s controller every ``period_s`` after ``t_s`` (None: stop it)."""
        self.period_s[drone] = np.inf if period_s is None else period_s
        self.due_s[drone] = np.inf if period_s is None else t_s + period_s
        self.next_s = float(self.due_s.min(initial=math.inf))

    def clear(self) -> None:
        """Stop every controller."""
        self.period_s.fill(np.inf)
        self.due_s.fill(np.inf)
        self.next_s = math.inf

    def take_due(self, t_s: float) -> np.ndarray:
        """Ids (sorted) of the controllers due by ``t_s``; their next due times are set."""
        due = np.flatnonzero(self.due_s <= t_s + _EPS_S)
        nxt = self.due_s[due] + self.period_s[due]
        late = nxt <= t_s + _EPS_S
        nxt[late] = t_s + self.period_s[due[late]]
        self.due_s[due] = nxt
        self.next_s = float(self.due_s.min(initial=math.inf))
        return due
