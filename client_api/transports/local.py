"""The embedded simulator: a :class:`server.sim.engine.Engine` in this process.

Imported only when a script runs without a course server, so ``import client_api`` never
loads the simulator.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence

import numpy as np

from client_api.errors import DroneIdError, ShowTimeLimitError
from client_api.protocol import Command, CommandStatus, OnboardTick, Phase, SensorReading, Telemetry
from client_api.transports.base import Transport


class LocalTransport(Transport):
    """Drives an in-process engine; every blocking call steps it in simulated time."""

    def __init__(self, config) -> None:
        from server.sim.engine import Engine  # lazy: the simulator is heavy and server-side

        self.engine = Engine(config)
        self.n_drones = self.engine.n_drones
        self.engine.onboard_hook = self._onboard_tick

    @property
    def time_s(self) -> float:
        return self.engine.time_s

    @property
    def home_positions(self) -> np.ndarray:
        return self.engine.home_positions

    def submit(self, command: Command) -> CommandStatus:
        return self.engine.submit(command)

    def status(self, seq: int) -> CommandStatus:
        return self.engine.status(seq)

    def poll(self, seq: int) -> CommandStatus:
        status = self.engine.status(seq)
        if status.phase in (Phase.DONE, Phase.FAILED):
            return status
        self.engine.await_report(status.drone, self.engine.last_report_s(status.drone))
        self._raise_if_time_limit()  # else a polling loop would spin at the limit for ever
        return self.engine.status(seq)

    def wait_finished(self, seqs: Sequence[int], timeout_s: float | None) -> bool:
        pending = deque(seqs)

        def all_finished() -> bool:
            # Commands finish roughly in submission order: drop finished ones from the front
            # so each step costs O(1) however many commands a parallel block queued.
            while pending and self.engine.status(pending[0]).phase in (Phase.DONE, Phase.FAILED):
                pending.popleft()
            return not pending

        finished = self.engine.run_until(all_finished, timeout_s=timeout_s)
        if not finished:
            self._raise_if_time_limit()
        return finished

    def sleep(self, seconds: float) -> None:
        self.engine.advance(seconds)
        self._raise_if_time_limit()

    def telemetry(self, drone: int) -> Telemetry:
        report = self.engine.read_telemetry(drone)
        self._raise_if_time_limit()  # else a polling loop would spin at the limit for ever
        return report

    def sense(self, drone: int, radius_m: float | None) -> SensorReading:
        self._check_id(drone)
        return self.engine.sense([drone], radius_m)[0]

    def set_velocity(self, drone: int, velocity_mps: tuple[float, float, float]) -> None:
        self._check_id(drone)
        self.engine.stream_velocity(drone, velocity_mps)

    def set_onboard(self, drone: int, period_s: float | None) -> None:
        self._check_id(drone)
        self.engine.register_onboard(drone, period_s)

    def finish(self, land_reason: str | None = None):
        return self.engine.finish(land_reason)

    def _onboard_tick(self, tick: OnboardTick) -> list:
        if self.onboard_handler is None:
            return [None] * len(tick.states)
        return self.onboard_handler(tick)

    def _check_id(self, drone: int) -> None:
        if isinstance(drone, bool) or not isinstance(drone, int) \
                or not 0 <= drone < self.n_drones:
            raise DroneIdError(f"there is no drone {drone!r} in this show: valid ids are 0 to "
                               f"{self.n_drones - 1}")

    def _raise_if_time_limit(self) -> None:
        if self.engine.time_limit_reached:
            limit = self.engine.config.time_limit_s
            raise ShowTimeLimitError(
                f"the show reached its time limit of {limit:g} s of simulated time; the script "
                "was cut off here (raise the limit with --time-limit, or end the script sooner)")
