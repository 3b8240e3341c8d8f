"""The seeds' fixed-wing-style vehicle: planar, 0 < v_min ≤ ‖v‖ ≤ v_max, |θ̇| ≤ θ̇_max.

It cannot hover or turn on the spot. Driven by an acceleration command u (the same command a
point-mass quadrotor takes, so every controller runs on both), one step of dt seconds:

    v* = v + u dt                                    (what u asks for)
    θ' = θ + clip(wrap(∠v* − θ), ±θ̇_max dt)          (turn towards it, rate-limited)
    s' = clip(v* · ĥ', s ± a_max dt, [v_min, v_max])  (the part of v* along the new heading,
                                                       accel- and speed-limited)
    v' = s' (cos θ', sin θ'),   x' = x + v' dt

Shapes: any leading axes (K worlds × N vehicles), last axis 2. Units m, m/s, m/s², rad/s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def wrap(angle: np.ndarray) -> np.ndarray:
    """An angle (rad) wrapped to [−π, π)."""
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi


@dataclass(frozen=True)
class FixedWing:
    """Limits: speeds m/s, ``turn_rate_max`` rad/s, ``accel_max`` m/s² along the track."""

    v_min: float = 8.0
    v_max: float = 16.0
    turn_rate_max: float = 0.6
    accel_max: float = 4.0

    def __post_init__(self) -> None:
        if not 0 < self.v_min <= self.v_max:
            raise ValueError(f"a fixed wing needs 0 < v_min <= v_max, got v_min={self.v_min} "
                             f"v_max={self.v_max}")
        if self.turn_rate_max <= 0 or self.accel_max <= 0:
            raise ValueError("turn_rate_max and accel_max must be positive")

    def initial_velocity(self, heading: np.ndarray, speed: float | None = None) -> np.ndarray:
        """Velocity (..., 2) flying along ``heading`` (rad) at ``speed`` (default v_min)."""
        s = self.v_min if speed is None else float(np.clip(speed, self.v_min, self.v_max))
        return s * np.stack([np.cos(heading), np.sin(heading)], axis=-1)

    def step(self, x: np.ndarray, v: np.ndarray, u: np.ndarray, dt: float
             ) -> tuple[np.ndarray, np.ndarray]:
        """(x', v') after dt seconds of acceleration command ``u`` (..., 2)."""
        want = v + u * dt
        heading = np.arctan2(v[..., 1], v[..., 0])
        speed = np.linalg.norm(v, axis=-1)
        turn = np.clip(wrap(np.arctan2(want[..., 1], want[..., 0]) - heading),
                       -self.turn_rate_max * dt, self.turn_rate_max * dt)
        h = heading + turn
        along = np.stack([np.cos(h), np.sin(h)], axis=-1)
        dv = self.accel_max * dt
        new_speed = np.clip(np.clip(np.sum(want * along, axis=-1), speed - dv, speed + dv),
                            self.v_min, self.v_max)
        v_new = new_speed[..., None] * along
        return x + v_new * dt, v_new
