"""K leader worlds stepped as one fleet in one numpy call: the core of the Gymnasium envs.

State (seeds 001/002, §2.1), each world:

    s = (d_target / k_r, tanh‖F_rep‖, θ_target, θ_F, θ_heading)

d_target the distance to the goal (m), F_rep the APF repulsion of the obstacles within the
sensor range (``control.apf``), θ_target and θ_F the bearings of the goal and of the combined
force F_att + F_rep relative to the heading, θ_heading the heading; angles wrapped and divided
by π. Action a ∈ [−1, 1]: the heading rate a θ̇_max (θ̇_max = ``turn_rate_rad_s``). Speed
from the attractive field: s = clip(k_v d_target, v_min, min(v_max, cruise)). The vehicle
turns the wanted velocity into motion under its own limits (``control.fixed_wing`` or
``control.point_mass``).

Rewards, as the seeds give them (|a|/a_max = |a| here):

    R_a = −(|a|/a_max − 0.5)                 if |a|/a_max > 0.3, else 0
    R_F = clip(−4 ‖F_rep‖, −4, 4)
    R_θ = −2 |θ_l − θ_target| + 0.4          if ‖F_rep‖ < 0.1 and |θ_l − θ_target| > 0.2, else 0
    R_r = exp(−d_target / 200) + ḋ / 5       ḋ = −Δd/Δt, the rate the distance shrinks (m/s)
    R_end: + end_reward (1 + (1 − d/r_goal)) on reaching the goal (scaled by final proximity),
           − end_reward on a collision, − end_reward/2 on a timeout or straying beyond
           ``stray_factor`` × the initial distance.

The seeds give R_end only in words; its magnitudes, and ḋ's sign (the seeds' text contradicts
itself), are ours. Contact is continuous: a step's segment is tested against every circle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from control import apf
from control.fixed_wing import FixedWing, wrap
from control.learn.scenarios import Scenario, Worlds, sample
from control.point_mass import PointMass

OBS_DIM = 5


@dataclass(frozen=True)
class LeaderConfig:
    """The leader task's constants: dt s, k_r m, sensor range m, APF gains, rewards, limits."""

    dt: float = 0.5
    #: the heading rate of action ±1, rad/s (the vehicle's own limits still apply after it)
    turn_rate_rad_s: float = 0.6
    k_r: float = 500.0
    sensor_range_m: float = 80.0
    k_rep: float = 8000.0
    k_att: float = 0.02
    d_star_m: float = 50.0
    k_v: float = 0.1
    #: the leader's top speed command, m/s: below the vehicle's v_max so followers that fell
    #: behind (a detour round an obstacle) can catch up
    cruise_m_s: float = 12.0
    goal_radius_m: float = 10.0
    body_radius_m: float = 1.0
    max_steps: int = 300
    stray_factor: float = 1.5
    end_reward: float = 500.0


def segment_clearance(a: np.ndarray, b: np.ndarray, centers: np.ndarray) -> np.ndarray:
    """Distance (..., M) from centres (..., M, 2) to the segments a→b (..., 2)."""
    ab = (b - a)[..., None, :]
    t = np.clip(np.sum((centers - a[..., None, :]) * ab, -1)
                / np.maximum(np.sum(ab * ab, -1), 1e-12), 0.0, 1.0)
    return np.linalg.norm(a[..., None, :] + t[..., None] * ab - centers, axis=-1)


class LeaderFleet:
    """K worlds of one scenario; ``reset`` and ``step`` act on all of them as arrays."""

    def __init__(self, k: int, sc: Scenario, vehicle: FixedWing | PointMass | None = None,
                 config: LeaderConfig | None = None) -> None:
        self.k, self.scenario = k, sc
        self.vehicle = vehicle or FixedWing()
        self.cfg = config or LeaderConfig()
        self.x = np.zeros((k, 2))
        self.v = np.zeros((k, 2))
        self.heading = np.zeros(k)
        self.steps = np.zeros(k, dtype=np.int64)
        self.d0 = np.ones(k)
        self.d = np.ones(k)
        self.worlds = Worlds(np.zeros((k, 2)), np.zeros(k), np.zeros((k, sc.count, 2)),
                             np.zeros((k, sc.count)))

    def reset(self, rng: np.random.Generator, mask: np.ndarray | None = None) -> np.ndarray:
        """Fresh worlds where ``mask`` (K,) is true (all when None); returns all K states."""
        m = np.ones(self.k, dtype=bool) if mask is None else mask
        n = int(m.sum())
        if n:
            w = sample(self.scenario, rng, n)
            mine = (self.worlds.goal, self.worlds.heading0, self.worlds.centers,
                    self.worlds.radii)
            for old, new in zip(mine, (w.goal, w.heading0, w.centers, w.radii), strict=True):
                old[m] = new
            self.x[m] = 0.0
            self.heading[m] = w.heading0
            self.v[m] = self.vehicle.initial_velocity(w.heading0, self.vehicle.v_min)
            self.steps[m] = 0
            self.d0[m] = self.d[m] = np.linalg.norm(w.goal, axis=-1)
        return self.observe()

    def forces(self) -> tuple[np.ndarray, np.ndarray]:
        """(F_rep, F_att) (K, 2) on the leaders now, m/s²."""
        c = self.cfg
        rep = apf.circle_repulsion(self.x[:, None, :], self.worlds.centers,
                                   self.worlds.radii + c.body_radius_m, c.k_rep,
                                   c.sensor_range_m)[:, 0]
        att = apf.attraction(self.x, self.worlds.goal, c.k_att, c.d_star_m)
        return rep, att

    def observe(self) -> np.ndarray:
        """The K states (K, 5) float32 (the module docstring's s)."""
        rep, att = self.forces()
        to_goal = self.worlds.goal - self.x
        f = rep + att
        obs = np.stack([
            np.minimum(self.d / self.cfg.k_r, 2.0),
            np.tanh(np.linalg.norm(rep, axis=-1)),
            wrap(np.arctan2(to_goal[:, 1], to_goal[:, 0]) - self.heading) / np.pi,
            wrap(np.arctan2(f[:, 1], f[:, 0]) - self.heading) / np.pi,
            wrap(self.heading) / np.pi], axis=-1)
        return obs.astype(np.float32)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                               dict[str, np.ndarray]]:
        """Advance all K worlds by dt under heading-rate actions (K,) in [−1, 1].

        Returns (obs, reward, terminated, truncated, info) with info's ``success`` and
        ``collision`` (K,) bool. Worlds that end are not reset here (the caller chooses).
        """
        c, veh = self.cfg, self.vehicle
        a = np.clip(np.asarray(action, dtype=np.float64).reshape(self.k), -1.0, 1.0)
        rep, _ = self.forces()
        rep_norm = np.linalg.norm(rep, axis=-1)
        to_goal = self.worlds.goal - self.x
        heading_err = np.abs(wrap(self.heading - np.arctan2(to_goal[:, 1], to_goal[:, 0])))
        new_heading = self.heading + a * c.turn_rate_rad_s * c.dt
        speed = np.clip(c.k_v * self.d, veh.v_min, min(veh.v_max, c.cruise_m_s))
        want = speed[:, None] * np.stack([np.cos(new_heading), np.sin(new_heading)], -1)
        x_old = self.x
        self.x, self.v = veh.step(self.x, self.v, (want - self.v) / c.dt, c.dt)
        moved = np.linalg.norm(self.v, axis=-1) > 1e-9
        self.heading = np.where(moved, np.arctan2(self.v[:, 1], self.v[:, 0]), new_heading)
        d_old, self.d = self.d, np.linalg.norm(self.worlds.goal - self.x, axis=-1)
        self.steps += 1

        gap = segment_clearance(x_old, self.x, self.worlds.goal[:, None, :])[:, 0]
        success = gap <= c.goal_radius_m
        collision = np.any(segment_clearance(x_old, self.x, self.worlds.centers)
                           <= self.worlds.radii + c.body_radius_m, axis=-1) & ~success
        strayed = self.d > c.stray_factor * self.d0
        truncated = (self.steps >= c.max_steps) & ~success & ~collision
        terminated = success | collision | strayed

        r_a = np.where(np.abs(a) > 0.3, -(np.abs(a) - 0.5), 0.0)
        r_f = np.clip(-4.0 * rep_norm, -4.0, 4.0)
        r_theta = np.where((rep_norm < 0.1) & (heading_err > 0.2), -2.0 * heading_err + 0.4, 0.0)
        r_r = np.exp(-self.d / 200.0) + (d_old - self.d) / c.dt / 5.0
        r_end = np.select(
            [success, collision, strayed | truncated],
            [c.end_reward * (2.0 - np.minimum(gap, c.goal_radius_m) / c.goal_radius_m),
             -c.end_reward, -c.end_reward / 2], 0.0)
        reward = r_a + r_f + r_theta + r_r + r_end
        info = {"success": success, "collision": collision}
        return self.observe(), reward, terminated, truncated & ~terminated, info
