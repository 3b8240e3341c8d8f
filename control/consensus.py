"""The followers' consensus + APF law of seeds 001/002, vectorized over K worlds.

For follower i (of n) behind the leader L:

    u_i = −Σ_j b_ij [γ0 (x̂_i − x̂_j) + γ1 (v̂_i − v̂_j)] − h_i [γ0 x̂_i + γ1 v̂_i] + f_i
    x̂_i = x_i − (x_L + r'_i),   v̂_i = v_i − v_L

with b_ij = 1 when followers i ≠ j are within the sensor radius R_s (else 0), h_i = 1 (every
follower hears the leader) and f_i the APF repulsion (``control.apf``) from obstacles and from
the other drones (leader included) within the safety radius r0 = ``safety_radius_m``. The
offsets r'_i come from any planner Formation: point 0 is the leader, the others the followers;
they are world-frame (east, north): the formation keeps its compass orientation as the leader
turns, as a light-show formation does.
Units: metres, m/s, and u in m/s² (an acceleration command for a vehicle model).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from control import apf
from planner.formations.base import Formation


@dataclass(frozen=True)
class ConsensusGains:
    """γ0 (1/s²), γ1 (1/s), the sensor radius R_s (m), and the APF repulsion (k m³/s², r0 m)."""

    gamma0: float = 0.25
    gamma1: float = 1.0
    sensor_radius_m: float = 60.0
    k_rep: float = 8000.0
    safety_radius_m: float = 8.0
    obstacle_radius_m: float = 40.0


def offsets(formation: Formation, dims: int = 2) -> np.ndarray:
    """r'_i (n, dims): the followers' desired positions relative to the leader (point 0)."""
    if len(formation) < 2:
        raise ValueError(f"formation {formation.name!r} needs a leader and at least one "
                         f"follower, it has {len(formation)} point(s)")
    return formation.points[1:, :dims] - formation.points[0, :dims]


def diamond(spacing_m: float = 15.0) -> Formation:
    """The seeds' default: the leader at the centre of a diamond of 4 followers (x forward)."""
    s = float(spacing_m)
    pts = np.array([[0, 0, 0], [s, 0, 0], [0, s, 0], [-s, 0, 0], [0, -s, 0]], dtype=float)
    return Formation("diamond", pts, np.full((5, 3), 255, dtype=np.uint8))


def follower_control(x: np.ndarray, v: np.ndarray, x_leader: np.ndarray, v_leader: np.ndarray,
                     r_offsets: np.ndarray, gains: ConsensusGains,
                     centers: np.ndarray | None = None, radii: np.ndarray | None = None
                     ) -> np.ndarray:
    """u (K, n, D) for followers at ``x``, ``v`` (K, n, D) behind a leader (K, D).

    ``r_offsets`` (n, D); obstacles ``centers`` (K, M, D), ``radii`` (K, M) (or None for open
    space) repel inside ``gains.obstacle_radius_m`` of their surface.
    """
    x_hat = x - (x_leader[:, None, :] + r_offsets)
    v_hat = v - v_leader[:, None, :]
    rel = x[:, :, None, :] - x[:, None, :, :]
    n = x.shape[1]
    b = (np.linalg.norm(rel, axis=-1) <= gains.sensor_radius_m) & ~np.eye(n, dtype=bool)
    err = gains.gamma0 * x_hat + gains.gamma1 * v_hat                     # (K, n, D)
    # Σ_j b_ij (e_i − e_j) = deg_i e_i − Σ_j b_ij e_j
    consensus = b.sum(-1)[..., None] * err - np.einsum("kij,kjd->kid", b.astype(float), err)
    return -consensus - err + repulsion(x, x_leader, gains, centers, radii)


def repulsion(x: np.ndarray, x_leader: np.ndarray, gains: ConsensusGains,
              centers: np.ndarray | None = None, radii: np.ndarray | None = None) -> np.ndarray:
    """f_i (K, n, D), m/s²: APF repulsion on followers ``x`` from the other drones (leader
    included) within ``gains.safety_radius_m`` and from obstacles within
    ``gains.obstacle_radius_m`` of their surface (none when ``centers`` is None)."""
    everyone = np.concatenate([x_leader[:, None, :], x], axis=1)
    f = apf.neighbour_repulsion(everyone, gains.k_rep, gains.safety_radius_m)[:, 1:]
    if centers is not None:
        f = f + apf.circle_repulsion(x, centers, radii, gains.k_rep, gains.obstacle_radius_m)
    return f


def formation_error(x: np.ndarray, x_leader: np.ndarray, r_offsets: np.ndarray) -> np.ndarray:
    """Mean distance (K,) metres of the followers from their slots x_L + r'_i."""
    return np.linalg.norm(x - (x_leader[:, None, :] + r_offsets), axis=-1).mean(-1)
