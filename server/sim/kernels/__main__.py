"""``python -m server.sim.kernels``: compile (or load) every simulator kernel once.

The first run on a machine compiles the kernels (about ten seconds in all) and caches them
beside their modules; later runs only load them. ``scripts/setup.sh`` runs this after
installing, so a student's first show does not stop to compile. Flies two tiny shows, one per
fidelity, through every kernel (segments, physics, velocity mode, collisions, obstacles,
recording).
"""

from __future__ import annotations

import time

from client_api.protocol import Goto, Takeoff
from planner.obstacles import Cylinder
from server.sim.config import EngineConfig
from server.sim.engine import Engine


def warm_up() -> float:
    """Run every kernel at least once; returns the seconds it took."""
    start = time.perf_counter()
    for fidelity in ("dynamic", "kinematic"):
        engine = Engine(EngineConfig(n_drones=3, fidelity=fidelity, obstacles=(
            Cylinder(centre_m=(2.5, 0.0), radius_m=0.2, height_m=5.0),)))
        for drone in range(3):
            engine.submit(Takeoff(drone=drone, altitude_m=2.0))
        engine.submit(Goto(drone=0, x_m=2.0, y_m=0.0, z_m=2.0, speed_mps=1.0))
        engine.advance(3.0)
        engine.stream_velocity(1, (0.5, 0.0, 0.0))  # velocity mode
        engine.advance(0.5)
        engine.finish()
    return time.perf_counter() - start


if __name__ == "__main__":
    print(f"simulator kernels ready ({warm_up():.1f} s)")
