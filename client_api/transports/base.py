"""The one interface every transport implements (local engine, grader pipe, course server).

A transport moves wire messages (:mod:`client_api.protocol`) and, in every mode, lets the
script drive the simulated clock: a blocking call steps the simulator until its condition holds, so
runs are deterministic and need no background thread.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from types import MappingProxyType

import numpy as np

from client_api.protocol import Command, CommandStatus, OnboardTick, SensorReading, Telemetry


class Transport(ABC):
    """A connection to one show's simulator."""

    #: Number of drones in the show; valid ids are ``range(n_drones)``.
    n_drones: int
    #: Runs the script's on-board controllers for one tick (set by the Show): one velocity
    #: (m/s) or None per state. Blocking calls invoke it at every on-board tick they pass.
    onboard_handler: Callable[[OnboardTick], list] | None = None
    #: Drones the show flies itself (an assignment's leader): id -> why a script may not
    #: connect to them. Read-only; set from the show's description.
    scripted_drones: Mapping[int, str] = MappingProxyType({})

    @property
    @abstractmethod
    def time_s(self) -> float:
        """Current show time, seconds since the show started."""

    @property
    @abstractmethod
    def home_positions(self) -> np.ndarray:
        """(N, 3) float64 metres: where each drone started, landed."""

    @abstractmethod
    def submit(self, command: Command) -> CommandStatus:
        """Hand a command to the ground station. A refused command comes back FAILED."""

    @abstractmethod
    def status(self, seq: int) -> CommandStatus:
        """Where command ``seq`` is now."""

    @abstractmethod
    def poll(self, seq: int) -> CommandStatus:
        """Where command ``seq`` is after one round trip to its drone: show time runs to the
        drone's next report (at most one TDMA frame plus the latency) unless the command has
        already finished. The script's unread telemetry stays unread."""

    @abstractmethod
    def wait_finished(self, seqs: Sequence[int], timeout_s: float | None) -> bool:
        """Advance show time until every command in ``seqs`` is DONE or FAILED.

        Returns False if ``timeout_s`` (simulated seconds) passed first. Raises
        :class:`~client_api.errors.ShowTimeLimitError` when the show's time limit is reached.
        """

    @abstractmethod
    def sleep(self, seconds: float) -> None:
        """Let ``seconds`` of show time pass."""

    @abstractmethod
    def telemetry(self, drone: int) -> Telemetry:
        """A report of ``drone`` the script has not read yet, as a real read takes a round
        trip: at once if the ground station has heard from the drone since the last read, else
        after show time runs to its next report (at most one TDMA frame plus the latency).
        Raises :class:`~client_api.errors.ShowTimeLimitError` at the time limit."""

    @abstractmethod
    def sense(self, drone: int, radius_m: float | None) -> SensorReading:
        """The drone's on-board sensor reading now (no show time passes)."""

    @abstractmethod
    def set_velocity(self, drone: int, velocity_mps: tuple[float, float, float]) -> None:
        """Stream a velocity setpoint to ``drone`` through the link (returns at once)."""

    @abstractmethod
    def set_onboard(self, drone: int, period_s: float | None) -> None:
        """Run ``drone``'s on-board controller every ``period_s`` from now (None: stop it):
        blocking calls then call :attr:`onboard_handler` at each of its ticks."""

    @abstractmethod
    def finish(self, land_reason: str | None = None):
        """End the script's part: run until every drone is idle or the time limit, and return
        the show's :class:`~planner.recording.Recording` (None where the recording stays on
        the server). With ``land_reason`` (the script stopped early) the show first lands
        every drone still flying and records an ``auto_land`` event with that reason."""
