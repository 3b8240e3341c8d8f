"""Speed- and acceleration-limited time scaling of a straight segment (trapezoidal velocity).

A drone flying a segment of length ``L`` at path speed ``v`` with path acceleration ``a``
accelerates at ``a`` to the peak speed ``v_peak = min(v, sqrt(L a))``, cruises, and brakes
at ``a`` to rest at the goal. Short segments never reach ``v`` (a triangular profile).
Everything is vectorized: arguments broadcast against each other (one value per drone).

The simulator's setpoints (``server.sim.setpoints``) and the planner use these same
functions, so a planned show and a flown one have the same timing.

Units: metres, seconds, m/s, m/s^2. Invariants: ``0 <= s <= L``, ``0 <= s_dot <= v_peak``,
``|s_ddot| <= a``; ``s(0) = 0`` and ``s(duration) = L``; a zero-length segment lasts 0 s.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from planner.limits import DroneLimits

ArrayLike = np.ndarray | float


class Trapezoid(NamedTuple):
    """The precomputed shape of trapezoidal profiles, one entry per segment.

    ``peak_speed_mps`` is the highest path speed reached, ``ramp_s`` the time spent
    accelerating (and, equally, braking), ``duration_s`` the whole segment.
    """

    length_m: np.ndarray
    accel_mps2: np.ndarray
    peak_speed_mps: np.ndarray
    ramp_s: np.ndarray
    duration_s: np.ndarray

    @classmethod
    def of(cls, length_m: ArrayLike, speed_mps: ArrayLike, accel_mps2: ArrayLike) -> Trapezoid:
        """Shape the profiles; raises ValueError for negative lengths or non-positive limits."""
        length = np.asarray(length_m, dtype=np.float64)
        speed = np.asarray(speed_mps, dtype=np.float64)
        accel = np.asarray(accel_mps2, dtype=np.float64)
        # (x >= 0) & (x < inf) is False for NaN, inf and negatives alike; methods, not
        # np.all: this runs for every few commands the engine starts
        if not ((length >= 0) & (length < np.inf)).all():
            raise ValueError("segment length must be finite and >= 0 m")
        if not ((speed > 0) & (speed < np.inf)).all():
            raise ValueError("speed must be finite and > 0 m/s")
        if not ((accel > 0) & (accel < np.inf)).all():
            raise ValueError("acceleration must be finite and > 0 m/s^2")
        peak = np.minimum(speed, np.sqrt(length * accel))
        ramp = peak / accel
        cruise = np.divide(length, peak, out=np.zeros(np.broadcast(length, peak).shape),
                           where=peak > 0) - ramp
        # For a triangular profile cruise is exactly 0 up to rounding; never let it go negative.
        duration = 2.0 * ramp + np.maximum(cruise, 0.0)
        return cls(length, accel, peak, ramp, duration)

    def sample(self, tau_s: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Arc length ``s`` (m), path speed (m/s) and path acceleration (m/s^2) at ``tau_s``.

        ``tau_s`` is the time since the segment began; it is clipped to ``[0, duration]``, so
        before the start the drone is at rest at 0 and after the end at rest at ``L``.
        """
        tau = np.minimum(np.maximum(tau_s, 0.0), self.duration_s)
        t_accel = np.minimum(tau, self.ramp_s)
        t_brake = np.maximum(tau - (self.duration_s - self.ramp_s), 0.0)
        a, v = self.accel_mps2, self.peak_speed_mps
        # Accelerating, cruising, braking: s = a/2 (t_a^2 - t_b^2) + v (t_cruise + t_b), where
        # tau = t_a + t_cruise + t_b.
        ramp_gap = t_accel - t_brake
        s = 0.5 * a * ramp_gap * (t_accel + t_brake) + v * (tau - t_accel)
        s = np.minimum(s, self.length_m)  # rounding must not carry a drone past its goal
        s_dot = np.maximum(a * ramp_gap, 0.0)  # no -1e-15 at the very end
        accelerating = tau < self.ramp_s
        braking = (t_brake > 0) & (tau < self.duration_s)
        s_ddot = a * (accelerating.astype(np.float64) - braking)
        return s, s_dot, s_ddot


def segment_duration(length_m: ArrayLike, speed_mps: ArrayLike,
                     accel_mps2: ArrayLike) -> np.ndarray:
    """Seconds to fly ``length_m`` from rest to rest at most ``speed_mps`` and ``accel_mps2``."""
    return Trapezoid.of(length_m, speed_mps, accel_mps2).duration_s


def sample(length_m: ArrayLike, speed_mps: ArrayLike, accel_mps2: ArrayLike,
           tau_s: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(s, s_dot, s_ddot)`` of the trapezoidal profile at ``tau_s`` seconds into the segment."""
    return Trapezoid.of(length_m, speed_mps, accel_mps2).sample(tau_s)


def max_speed_along(direction_unit: np.ndarray, limits: DroneLimits) -> np.ndarray:
    """Highest path speed (m/s) along each unit direction (k,3) that respects every axis limit.

    The horizontal component must stay within ``max_speed_horizontal_mps``, a climb within
    ``max_speed_up_mps`` and a descent within ``max_speed_down_mps``. A zero direction (no
    motion) gets ``inf``.
    """
    d = np.asarray(direction_unit, dtype=np.float64).reshape(-1, 3)
    horizontal = np.hypot(d[:, 0], d[:, 1])
    vertical_limit = np.where(d[:, 2] > 0, limits.max_speed_up_mps, limits.max_speed_down_mps)
    inf = np.full(d.shape[0], np.inf)
    cap_h = np.divide(limits.max_speed_horizontal_mps, horizontal, out=inf.copy(),
                      where=horizontal > 0)
    vz = np.abs(d[:, 2])
    cap_v = np.divide(vertical_limit, vz, out=inf, where=vz > 0)
    return np.minimum(cap_h, cap_v)


def axis_limited_speed(direction_unit: np.ndarray, speed_mps: ArrayLike,
                       limits: DroneLimits) -> np.ndarray:
    """``speed_mps`` (k,) capped so that each axis of the motion respects ``limits``."""
    return np.minimum(np.asarray(speed_mps, dtype=np.float64), max_speed_along(direction_unit,
                                                                               limits))


def exceeds_speed_limit(direction_unit: np.ndarray, speed_mps: ArrayLike, limits: DroneLimits,
                        rtol: float = 1e-9) -> np.ndarray:
    """True (k,) where the asked path speed is more than the drone can fly in that direction.

    The ground station refuses such a ``goto``; ``rtol`` forgives rounding in the asked speed.
    """
    cap = max_speed_along(direction_unit, limits)
    return np.asarray(speed_mps, dtype=np.float64) > cap * (1.0 + rtol)
