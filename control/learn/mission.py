"""Seeded Monte Carlo missions: a leader policy plus consensus-APF followers in K worlds at once.

Each of the K worlds is one episode: the leader (``policy``: states (K, 5) → actions (K,)) flies
the fleet's task; the followers, starting in their slots, fly ``control.consensus`` (or any
``FollowerLaw``, e.g. ``control.apf_followers``) on the same vehicle model. Per episode: leader
success, collision-free (no drone touched an obstacle and no two drones came within
``contact_m``), completion time (s, successful episodes), the formation error (m, followers
from their slots over the flight: the mean distance, and the root mean square, the seeds' "mean
squared error" in metres), the minimum obstacle clearance of any drone and of the leader alone
(m, to the obstacles' surfaces; the leader's over each step's segment, as its contact test).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from control import consensus
from control.learn.fleet import LeaderFleet, segment_clearance

Policy = Callable[[np.ndarray], np.ndarray]
#: ``law(x, v, x_leader, v_leader, offsets, gains, centers, radii) -> u`` with the arguments and
#: result of ``control.consensus.follower_control`` (the default law).
FollowerLaw = Callable[..., np.ndarray]


@dataclass(frozen=True)
class Outcome:
    """Per-episode results, arrays (K,)."""

    success: np.ndarray
    collision_free: np.ndarray
    time_s: np.ndarray
    formation_error_m: np.ndarray
    min_obstacle_clearance_m: np.ndarray
    formation_rms_m: np.ndarray
    leader_clearance_m: np.ndarray


def fly(fleet: LeaderFleet, policy: Policy, seed: int, formation=None,
        gains: consensus.ConsensusGains | None = None, contact_m: float = 2.0,
        law: FollowerLaw = consensus.follower_control) -> Outcome:
    """Fly ``fleet.k`` episodes drawn from ``seed``; ``formation`` None flies the leader alone;
    the followers fly ``law`` with ``gains``."""
    gains = gains or consensus.ConsensusGains()
    obs = fleet.reset(np.random.default_rng(seed))
    k, dt, veh = fleet.k, fleet.cfg.dt, fleet.vehicle
    offs = consensus.offsets(formation) if formation is not None else np.zeros((0, 2))
    x = fleet.x[:, None, :] + offs
    v = np.repeat(fleet.v[:, None, :], len(offs), axis=1)
    active = np.ones(k, dtype=bool)
    success, hit = np.zeros(k, dtype=bool), np.zeros(k, dtype=bool)
    steps, err_sum, sq_sum = np.zeros(k), np.zeros(k), np.zeros(k)
    clearance, leader_clearance = np.full(k, np.inf), np.full(k, np.inf)
    centers, radii = fleet.worlds.centers, fleet.worlds.radii
    while active.any():
        xl, vl = fleet.x.copy(), fleet.v.copy()
        obs, _, term, trunc, info = fleet.step(np.asarray(policy(obs)).reshape(k))
        gap = np.min(np.linalg.norm(fleet.x[:, None] - centers, axis=-1) - radii, axis=-1,
                     initial=np.inf)
        leader_gap = np.min(segment_clearance(xl, fleet.x, centers) - radii, axis=-1,
                            initial=np.inf)
        leader_clearance = np.where(active, np.minimum(leader_clearance, leader_gap),
                                    leader_clearance)
        if len(offs):
            u = law(x, v, xl, vl, offs, gains, centers, radii)
            x_new, v = veh.step(x, v, u, dt)
            seg = segment_clearance(x, x_new, centers[:, None]) - radii[:, None]  # (K, n, M)
            x = x_new
            seg_gap = seg.min(axis=(1, 2), initial=np.inf)
            gap = np.minimum(gap, seg_gap)
            every = np.concatenate([fleet.x[:, None], x], axis=1)
            pair = np.linalg.norm(every[:, :, None] - every[:, None], axis=-1)
            pair[:, np.arange(pair.shape[1]), np.arange(pair.shape[1])] = np.inf
            hit |= active & ((seg_gap <= 0) | (pair.min(axis=(1, 2)) < contact_m))
            slot_gap = np.linalg.norm(x - (fleet.x[:, None] + offs), axis=-1)   # (K, n)
            err_sum += np.where(active, slot_gap.mean(-1), 0.0)
            sq_sum += np.where(active, (slot_gap ** 2).mean(-1), 0.0)
        clearance = np.where(active, np.minimum(clearance, gap), clearance)
        hit |= active & info["collision"]
        success |= active & info["success"]
        steps += active
        active &= ~(term | trunc)
    per_step = np.maximum(steps, 1)
    none = np.full(k, np.nan)
    return Outcome(success, ~hit, np.where(success, steps * dt, np.nan),
                   err_sum / per_step if len(offs) else none, clearance,
                   np.sqrt(sq_sum / per_step) if len(offs) else none, leader_clearance)
