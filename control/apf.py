"""Khatib's artificial potential field, vectorized over any leading batch axes.

Attraction to the goal g (quadratic inside ``d_star``, conic outside, so it stays bounded far
from the goal; Latombe's combined form of Khatib's well):

    U_att = ½ k_att d²                         for d ≤ d*,   F_att = −k_att (x − g)
    U_att = k_att d* d − ½ k_att d*²           for d > d*,   F_att = −k_att d* (x − g) / d

Repulsion from each source p (an obstacle surface or a neighbour) at clearance r:

    U_rep = ½ k (1/r − 1/r0)²   for r < r0, else 0
    F_rep = −∇U_rep = k (1/r − 1/r0) (1/r²) n̂,   n̂ the unit vector from p's closest point to x

Units: positions metres, gains chosen so forces are accelerations (m/s²); ``k`` in m³/s²,
``k_att`` in 1/s². A clearance r ≤ 0 (inside the obstacle) is clamped to ``r_min`` so the force
stays finite and still points outward.
"""

from __future__ import annotations

import numpy as np

#: Clearance floor, metres: the repulsion is evaluated at max(r, R_MIN) so it stays finite.
R_MIN = 1e-3


def attraction(x: np.ndarray, goal: np.ndarray, k_att: float, d_star: float = np.inf
               ) -> np.ndarray:
    """F_att (..., D) for positions ``x`` (..., D) towards ``goal`` (broadcastable to x)."""
    diff = np.asarray(x, dtype=np.float64) - goal
    d = np.linalg.norm(diff, axis=-1, keepdims=True)
    scale = np.where(d > d_star, d_star / np.maximum(d, R_MIN), 1.0)
    return -k_att * scale * diff


def repulsion_potential(r: np.ndarray, k: float, r0: float) -> np.ndarray:
    """U_rep = ½ k (1/r − 1/r0)² inside r0, 0 outside; ``r`` clearances in metres."""
    r = np.maximum(np.asarray(r, dtype=np.float64), R_MIN)
    return np.where(r < r0, 0.5 * k * (1.0 / r - 1.0 / r0) ** 2, 0.0)


def repulsion_magnitude(r: np.ndarray, k: float, r0: float) -> np.ndarray:
    """‖F_rep‖ = −dU/dr = k (1/r − 1/r0) / r² inside r0, 0 outside."""
    r = np.maximum(np.asarray(r, dtype=np.float64), R_MIN)
    return np.where(r < r0, k * (1.0 / r - 1.0 / r0) / r**2, 0.0)


def circle_repulsion(x: np.ndarray, centers: np.ndarray, radii: np.ndarray, k: float,
                     r0: float) -> np.ndarray:
    """Total repulsion (..., N, D) on points ``x`` (..., N, D) from circles/spheres.

    ``centers`` (..., M, D) and ``radii`` (..., M) share x's leading axes; the clearance is the
    distance to the surface, ‖x − c‖ − radius.
    """
    rel = x[..., :, None, :] - centers[..., None, :, :]          # (..., N, M, D)
    dist = np.linalg.norm(rel, axis=-1)                           # (..., N, M)
    mag = repulsion_magnitude(dist - radii[..., None, :], k, r0)
    unit = rel / np.maximum(dist, R_MIN)[..., None]
    return np.sum(mag[..., None] * unit, axis=-2)


def neighbour_repulsion(x: np.ndarray, k: float, r0: float) -> np.ndarray:
    """Repulsion (..., N, D) on each of the points ``x`` (..., N, D) from all the others."""
    rel = x[..., :, None, :] - x[..., None, :, :]                # (..., N, N, D)
    dist = np.linalg.norm(rel, axis=-1)
    n = x.shape[-2]
    eye = np.eye(n, dtype=bool)
    mag = np.where(eye, 0.0, repulsion_magnitude(np.where(eye, np.inf, dist), k, r0))
    unit = rel / np.maximum(dist, R_MIN)[..., None]
    return np.sum(mag[..., None] * unit, axis=-2)
