"""A quadrotor as a point mass (the seeds' double integrator ẋ = v, v̇ = u) with its limits.

One step of dt seconds under the acceleration command u:

    v' = clip_norm(v + clip_norm(u, a_max) dt, v_max),   x' = x + v' dt

Unlike ``control.fixed_wing.FixedWing`` it may hover and turn on the spot. Shapes: any leading
axes (K worlds × N vehicles), last axis the dimension (2 or 3). Units m, m/s, m/s².
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def clip_norm(a: np.ndarray, limit: float) -> np.ndarray:
    """``a`` scaled down along its last axis wherever its norm exceeds ``limit``."""
    n = np.linalg.norm(a, axis=-1, keepdims=True)
    return a * np.minimum(1.0, limit / np.maximum(n, 1e-12))


@dataclass(frozen=True)
class PointMass:
    """Limits: ``v_max`` m/s, ``accel_max`` m/s² (a show quadrotor's horizontal envelope)."""

    v_max: float = 16.0
    accel_max: float = 6.0
    v_min: float = 0.0

    def initial_velocity(self, heading: np.ndarray, speed: float | None = None) -> np.ndarray:
        """Velocity (..., 2) along ``heading`` (rad) at ``speed`` (default hovering, 0)."""
        s = 0.0 if speed is None else min(float(speed), self.v_max)
        return s * np.stack([np.cos(heading), np.sin(heading)], axis=-1)

    def step(self, x: np.ndarray, v: np.ndarray, u: np.ndarray, dt: float
             ) -> tuple[np.ndarray, np.ndarray]:
        """(x', v') after dt seconds of acceleration command ``u``."""
        v_new = clip_norm(v + clip_norm(u, self.accel_max) * dt, self.v_max)
        return x + v_new * dt, v_new
