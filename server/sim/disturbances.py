"""Seeded disturbances for the dynamic fleet: wind (steady plus gusts) and position-sensor noise.

Both are off by default (the fleet gets ``None``). Each owns a :class:`numpy.random.Generator`
seeded from its ``seed``, so the same seed and the same sequence of calls give bit-identical
draws. Arrays are structure-of-arrays, shape (3, N): one row per axis.

* :class:`Wind`: the air velocity (m/s) at each drone is ``steady_mps`` plus a gust that is an
  independent Ornstein-Uhlenbeck process per drone and axis, with standard deviation
  ``gust_std_mps`` and correlation time ``gust_time_s``, advanced with its exact discretisation
  (so the statistics do not depend on the step). The fleet applies it through its linear drag:
  the drag force is ``-c (v - wind)``.
* :class:`PositionNoise`: zero-mean Gaussian error of standard deviation ``std_m`` per axis,
  drawn afresh every step and added to the position the controller sees (GNSS/RTK-like).
"""

from __future__ import annotations

import numpy as np


class Wind:
    """Air velocity at each of ``n`` drones: steady plus seeded gusts."""

    def __init__(self, n: int, steady_mps: tuple[float, float, float] = (0.0, 0.0, 0.0),
                 gust_std_mps: float = 0.0, gust_time_s: float = 2.0, seed: int = 0) -> None:
        if gust_std_mps < 0:
            raise ValueError(f"gust standard deviation must be >= 0 m/s, got {gust_std_mps}")
        if not gust_time_s > 0:
            raise ValueError(f"gust correlation time must be > 0 s, got {gust_time_s}")
        if not np.all(np.isfinite(steady_mps)):
            raise ValueError("steady wind must be finite (m/s per axis)")
        self.steady_mps = np.asarray(steady_mps, dtype=np.float64).reshape(3, 1)
        self.gust_std_mps = float(gust_std_mps)
        self.gust_time_s = float(gust_time_s)
        self._rng = np.random.default_rng(seed)
        self.gust_mps = self._rng.standard_normal((3, n)) * self.gust_std_mps

    def step(self, dt_s: float) -> np.ndarray:
        """Advance the gusts by ``dt_s`` and return the air velocity (3, N), m/s."""
        if self.gust_std_mps > 0:
            keep = np.exp(-dt_s / self.gust_time_s)
            fresh = self.gust_std_mps * np.sqrt(1.0 - keep * keep)
            self.gust_mps *= keep
            self.gust_mps += fresh * self._rng.standard_normal(self.gust_mps.shape)
        return self.steady_mps + self.gust_mps


class PositionNoise:
    """Gaussian position-sensor error for ``n`` drones, ``std_m`` per axis."""

    def __init__(self, n: int, std_m: float, seed: int = 0) -> None:
        if not std_m >= 0:
            raise ValueError(f"position noise standard deviation must be >= 0 m, got {std_m}")
        self.n = n
        self.std_m = float(std_m)
        self._rng = np.random.default_rng(seed)

    def sample(self) -> np.ndarray:
        """A fresh error (3, N), metres."""
        return self.std_m * self._rng.standard_normal((3, self.n))
