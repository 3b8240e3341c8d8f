"""Shows for the reactive-control tests: embedded, or over the grader's pipe (a ShowHost in a
thread), so every call is checked on both."""

from __future__ import annotations

import pytest

from client_api.show import Show
from server.sim.config import EngineConfig, SensorConfig
from tests.runner.test_pipe import ThreadHost

#: Sensors without noise, for exact readings.
EXACT = SensorConfig(position_noise_m=0.0, velocity_noise_mps=0.0, distance_noise_m=0.0)


def make_show(kind: str, **settings) -> Show:
    """A show of ``EngineConfig(**settings)``: ``local`` (embedded) or ``pipe``."""
    config = EngineConfig(**settings)
    if kind == "local":
        return Show.from_config(config)
    return Show(ThreadHost(config).transport())


@pytest.fixture(params=["local", "pipe"])
def transport_kind(request) -> str:
    return request.param


def airborne(show: Show, altitude: float = 2.0) -> list:
    """Every drone of ``show`` taken off to ``altitude`` (blocking)."""
    drones = [show.connect(i) for i in range(show.n_drones)]
    with show.parallel():
        for d in drones:
            d.takeoff(altitude)
    return drones
