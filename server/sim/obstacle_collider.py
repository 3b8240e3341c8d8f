"""Drones hitting obstacles, caught continuously over each physics step.

:class:`ObstacleCollider` keeps the show's obstacles (:class:`planner.obstacles.ObstacleSet`)
and, each step, hands the drones' motion and the anchors' at the step's start and end to the
compiled swept test (:func:`server.sim.kernels.obstacles.obstacle_contacts`: see there for the
method). Moving obstacles move linearly within a step between their places at its start and
end; static ones cost no anchor update. :meth:`ObstacleCollider.nearest` answers where the
closest obstacle surface is for any points at any time, for sensing and the viewer.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from planner.obstacles import Cylinder, Nearest, ObstacleSet, Sphere
from server.sim.kernels.obstacles import obstacle_contacts


class ObstacleCollider:
    """The obstacles of one show of ``n`` drones of collision radius ``radius_m``."""

    def __init__(self, obstacles: Sequence[Cylinder | Sphere], radius_m: float, n: int) -> None:
        self.set = ObstacleSet(obstacles)
        self.radius_m = float(radius_m)
        self._cylinder = np.ascontiguousarray(self.set.is_cylinder)
        self._hit_drone = np.empty(n, dtype=np.intp)
        self._hit_obstacle = np.empty(n, dtype=np.intp)
        self._hit_frac = np.empty(n)
        self._scratch = (np.empty((3, n)), np.empty(n), np.empty(n), np.empty(n, dtype=np.intp))
        self._anchors_s = 0.0
        self._anchors = self.set.anchors(0.0)  # at ``_anchors_s``

    def __len__(self) -> int:
        return len(self.set)

    def anchors(self, t_s: float) -> np.ndarray:
        """The obstacles' anchors (K, 3) at ``t_s``: their place, displaced along the path."""
        if not self.set.any_moving or t_s == self._anchors_s:
            return self._anchors
        self._anchors_s, self._anchors = t_s, self.set.anchors(t_s)
        return self._anchors

    def check(self, p0: np.ndarray, p1: np.ndarray, alive: np.ndarray, t0_s: float,
              t1_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Alive drones (m,) ascending that touch an obstacle while moving from ``p0`` to
        ``p1`` (N, 3) between ``t0_s`` and ``t1_s``, the obstacle each touches first (m,) and
        the fraction of the step (m,) at which it does."""
        if not len(self.set):
            return np.empty(0, dtype=np.intp), np.empty(0, dtype=np.intp), np.empty(0)
        a0 = self.anchors(t0_s)
        a1 = self.anchors(t1_s)
        m = obstacle_contacts(np.ascontiguousarray(p0.T), np.ascontiguousarray(p1.T),
                              np.ascontiguousarray(alive, dtype=np.bool_), a0, a1,
                              self._cylinder, self.set.radius_m, self.set.height_m,
                              self.radius_m, *self._scratch, self._hit_drone,
                              self._hit_obstacle, self._hit_frac)
        return (self._hit_drone[:m].copy(), self._hit_obstacle[:m].copy(),
                self._hit_frac[:m].copy())

    def nearest(self, points: np.ndarray, t_s: float) -> Nearest:
        """Each of ``points`` (M, 3)'s nearest obstacle surface at ``t_s``
        (:meth:`planner.obstacles.ObstacleSet.nearest`)."""
        return self.set.nearest(points, t_s)
