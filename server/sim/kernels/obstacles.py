"""Swept drone–obstacle contact for one physics step: one compiled pass over drones × obstacles.

Within a step a drone moves in a straight line from ``p0`` to ``p1`` and an obstacle's anchor
from ``a0`` to ``a1`` (both straight: the step is short beside a path's legs), so the drone's
position relative to the anchor is ``rel(t) = (p0 - a0) + t ((p1 - p0) - (a1 - a0))``, ``t``
in [0, 1] the fraction of the step. The drone (a sphere of radius ``r``) touches the obstacle
when ``f(t) = sd(rel(t)) - r <= 0``, ``sd`` the signed distance to the solid
(the one :func:`planner.obstacles.surface` computes). ``sd`` is convex and 1-Lipschitz
in the point, so ``f`` is convex in ``t``: the first contact is 0 if ``f(0) <= 0``; else a
golden-section search for the minimum stops at the first point with ``f <= 0`` (none: no
contact), and bisection between 0 and that point finds the first root to ``2^-52`` of the step.
A thin obstacle crossed between two steps is caught.

Most pairs never reach the exact test (:func:`obstacle_contacts`): with ``m`` the midpoints
of the drone's and the anchor's motions and ``h`` the sum of their half-lengths, ``rel(t)``
stays within ``h`` of ``m_drone - m_anchor``, so a pair whose horizontal distance there
exceeds the solid's radius plus ``r + h``, or whose height is off the solid's vertical span by
more than ``r + h``, cannot touch (no square root per pair).

Units are metres. Drone positions are (3, N) float64 rows (the fleets' layout); obstacle anchors
(K, 3), radii and heights (K,) as :class:`planner.obstacles.ObstacleSet` holds them.
"""

from __future__ import annotations

import math

import numpy as np

from server.sim.kernels.jit import kernel

#: the golden section's interior fraction, (3 - sqrt 5) / 2
_GOLDEN = 0.3819660112501051
_GOLDEN_STEPS = 64  # shrinks the bracket to 0.618^64 ~ 4e-14 of the step
_BISECT_STEPS = 52


@kernel(inline=True)
def signed_distance(x: float, y: float, z: float, cylinder: bool, radius: float,
                    height: float) -> float:
    """Signed distance (m, negative inside) of the point (x, y, z), relative to the anchor, to
    a vertical cylinder (radius, height above the anchor) or a sphere (radius)."""
    if cylinder:
        rho = math.sqrt(x * x + y * y)
        out_r = max(rho - radius, 0.0)
        out_z = max(max(-z, z - height), 0.0)
        if out_r > 0.0 or out_z > 0.0:
            return math.sqrt(out_r * out_r + out_z * out_z)
        return -min(radius - rho, min(z, height - z))
    return math.sqrt(x * x + y * y + z * z) - radius


@kernel(inline=True)
def _gap(t: float, x: float, y: float, z: float, u: float, v: float, w: float, cylinder: bool,
         radius: float, height: float, drone_r: float) -> float:
    """``f(t)``: the signed clearance at fraction ``t`` of the motion (x, y, z) + t (u, v, w)."""
    return signed_distance(x + t * u, y + t * v, z + t * w, cylinder, radius, height) - drone_r


@kernel
def first_touch(x: float, y: float, z: float, u: float, v: float, w: float, cylinder: bool,
                radius: float, height: float, drone_r: float) -> float:
    """Fraction of the step at which the relative motion (x, y, z) + t (u, v, w) first comes
    within ``drone_r`` of the solid (0 if it starts there); NaN if it never does."""
    if _gap(0.0, x, y, z, u, v, w, cylinder, radius, height, drone_r) <= 0.0:
        return 0.0
    inside = -1.0
    if _gap(1.0, x, y, z, u, v, w, cylinder, radius, height, drone_r) <= 0.0:
        inside = 1.0
    else:
        lo, hi = 0.0, 1.0
        t1, t2 = _GOLDEN, 1.0 - _GOLDEN
        f1 = _gap(t1, x, y, z, u, v, w, cylinder, radius, height, drone_r)
        f2 = _gap(t2, x, y, z, u, v, w, cylinder, radius, height, drone_r)
        for _ in range(_GOLDEN_STEPS):
            if f1 <= 0.0:
                inside = t1
                break
            if f2 <= 0.0:
                inside = t2
                break
            if f1 < f2:
                hi, t2, f2 = t2, t1, f1
                t1 = lo + _GOLDEN * (hi - lo)
                f1 = _gap(t1, x, y, z, u, v, w, cylinder, radius, height, drone_r)
            else:
                lo, t1, f1 = t1, t2, f2
                t2 = hi - _GOLDEN * (hi - lo)
                f2 = _gap(t2, x, y, z, u, v, w, cylinder, radius, height, drone_r)
    if inside < 0.0:
        return np.nan
    outside = 0.0  # f > 0 here, f <= 0 at ``inside``: f convex, one crossing in between
    for _ in range(_BISECT_STEPS):
        mid = 0.5 * (outside + inside)
        if _gap(mid, x, y, z, u, v, w, cylinder, radius, height, drone_r) <= 0.0:
            inside = mid
        else:
            outside = mid
    return inside


@kernel
def obstacle_contacts(p0: np.ndarray, p1: np.ndarray, alive: np.ndarray, a0: np.ndarray,
                      a1: np.ndarray, cylinder: np.ndarray, radius: np.ndarray,
                      height: np.ndarray, drone_r: float, mid: np.ndarray, reach: np.ndarray,
                      best_t: np.ndarray, best_k: np.ndarray, hit_drone: np.ndarray,
                      hit_obstacle: np.ndarray, hit_frac: np.ndarray) -> int:
    """Each alive drone's first contact with an obstacle during the step.

    Drones move ``p0`` -> ``p1`` (rows (3, N)), anchors ``a0`` -> ``a1`` (K, 3). Writes, for
    the m drones that touch one, the drone (ascending), the obstacle it touches first (the
    lowest index on a tie) and the fraction of the step into ``hit_drone``, ``hit_obstacle``,
    ``hit_frac`` (N,); returns m. ``mid`` (3, N), ``reach``, ``best_t``, ``best_k`` (N,) are
    scratch: each drone's motion midpoint and half-length plus ``drone_r``, then its earliest
    contact so far. One pass per obstacle over the drones' contiguous rows (3-5x faster than
    the obstacles per drone: the reject test streams).
    """
    n = p0.shape[1]
    for i in range(n):
        mid[0, i] = 0.5 * (p0[0, i] + p1[0, i])
        mid[1, i] = 0.5 * (p0[1, i] + p1[1, i])
        mid[2, i] = 0.5 * (p0[2, i] + p1[2, i])
        dx, dy, dz = p1[0, i] - p0[0, i], p1[1, i] - p0[1, i], p1[2, i] - p0[2, i]
        reach[i] = 0.5 * math.sqrt(dx * dx + dy * dy + dz * dz) + drone_r
        best_t[i] = np.inf
        best_k[i] = -1
    for k in range(a0.shape[0]):
        ex, ey, ez = a1[k, 0] - a0[k, 0], a1[k, 1] - a0[k, 1], a1[k, 2] - a0[k, 2]
        half_o = 0.5 * math.sqrt(ex * ex + ey * ey + ez * ez)
        ox, oy, oz = a0[k, 0] + 0.5 * ex, a0[k, 1] + 0.5 * ey, a0[k, 2] + 0.5 * ez
        below = 0.0 if cylinder[k] else -radius[k]
        above = height[k] if cylinder[k] else radius[k]
        lo_z, hi_z = oz + below - half_o, oz + above + half_o
        base = radius[k] + half_o
        for i in range(n):
            rx = mid[0, i] - ox
            ry = mid[1, i] - oy
            span = base + reach[i]
            if rx * rx + ry * ry > span * span:
                continue
            z = mid[2, i]
            if z < lo_z - reach[i] or z > hi_z + reach[i] or not alive[i]:
                continue
            t = first_touch(p0[0, i] - a0[k, 0], p0[1, i] - a0[k, 1], p0[2, i] - a0[k, 2],
                            (p1[0, i] - p0[0, i]) - ex, (p1[1, i] - p0[1, i]) - ey,
                            (p1[2, i] - p0[2, i]) - ez, cylinder[k], radius[k], height[k],
                            drone_r)
            if t < best_t[i]:
                best_t[i] = t
                best_k[i] = k
    m = 0
    for i in range(n):
        if best_k[i] >= 0:
            hit_drone[m] = i
            hit_obstacle[m] = best_k[i]
            hit_frac[m] = best_t[i]
            m += 1
    return m
