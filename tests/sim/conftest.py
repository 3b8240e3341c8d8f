"""Fixtures shared by the simulator tests."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pytest

from server.sim.setpoints import SetpointTracks
from server.sim.vehicles import Fleet


@dataclass
class Flight:
    """What :func:`fly` logged after each step: times (T,), positions, setpoint positions,
    velocities (T,N,3) and total thrust (T,N)."""

    t: np.ndarray
    pos: np.ndarray
    sp_pos: np.ndarray
    vel: np.ndarray
    thrust: np.ndarray

    @property
    def error(self) -> np.ndarray:
        """(T,N) distance between each drone and its setpoint at the same instant, metres."""
        return np.linalg.norm(self.pos - self.sp_pos, axis=2)


@pytest.fixture
def fly() -> Callable[..., Flight]:
    """``fly(fleet, tracks, t0_s, seconds, dt_s=0.005, armed=None) -> Flight``: step the fleet
    along the tracks' setpoints (sampled at the start of each step, as the engine does, and
    at its end for a fleet that :attr:`~server.sim.vehicles.Fleet.follows_end`)."""

    def run(fleet: Fleet, tracks: SetpointTracks, t0_s: float, seconds: float,
            dt_s: float = 0.005, armed: np.ndarray | None = None) -> Flight:
        armed = np.ones(fleet.n, dtype=bool) if armed is None else armed
        steps = int(round(seconds / dt_s))
        log: dict[str, list] = {k: [] for k in ("t", "pos", "sp_pos", "vel", "thrust")}
        for k in range(steps):
            t = t0_s + k * dt_s
            end = tracks.sample(t + dt_s)[:2] if fleet.follows_end else None
            fleet.step(dt_s, *tracks.sample(t), armed, end=end)
            log["t"].append(t + dt_s)
            log["pos"].append(fleet.pos.copy())
            log["sp_pos"].append(tracks.sample(t + dt_s)[0].copy())
            log["vel"].append(fleet.vel.copy())
            log["thrust"].append(np.array(getattr(fleet, "thrust_n", np.zeros(fleet.n))))
        return Flight(*(np.array(log[k]) for k in ("t", "pos", "sp_pos", "vel", "thrust")))

    return run
