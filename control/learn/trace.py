"""One seeded evaluation episode with its trajectory: what ``showlab learn view`` plays.

:func:`trace_episode` flies the episode ``showlab learn eval --episodes 1 --seed S`` flies (one
world of the scenario drawn from ``seed``, the leader ``policy`` with consensus-APF followers
in the default diamond, :func:`control.learn.mission.fly`) and keeps every step of it. The
trajectory is taped from the vehicle model's ``step`` (leader calls have positions (1, 2),
followers' (1, n, 2)), so it is exactly the flight ``fly`` scored, not a re-implementation;
the outcome is ``fly``'s own. Pure numpy (a checkpoint policy needs the ``[learn]`` extra to
load, not to fly).

Units: metres, seconds, m/s². Invariants: ``leader`` (T, 2) and ``followers`` (T, n, 2) are the
states at ``t`` = 0, dt, ..., (T − 1) dt, the first row the start; ``slots`` (T, n, 2) are the
followers' desired positions x_L + r'_i at the same instants.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from control import apf, consensus
from control.fixed_wing import FixedWing
from control.learn.fleet import LeaderFleet
from control.learn.mission import Outcome, Policy, fly
from control.learn.scenarios import scenario
from control.point_mass import PointMass
from control.vehicles import vehicle


@dataclass(frozen=True)
class EpisodeTrace:
    """One episode: its world, every step's states, the APF forces and ``fly``'s outcome."""

    scenario: str
    seed: int
    dt_s: float
    t_s: np.ndarray  # (T,)
    leader: np.ndarray  # (T, 2) m
    followers: np.ndarray  # (T, n, 2) m
    slots: np.ndarray  # (T, n, 2) m, x_L + r'_i
    goal: np.ndarray  # (2,) m
    goal_radius_m: float
    centers: np.ndarray  # (M, 2) m, the obstacles' centres
    radii: np.ndarray  # (M,) m
    #: APF repulsion on each drone (T, 1 + n, 2) m/s², the leader first: the leader's F_rep
    #: (``LeaderFleet.forces``' gains) and the followers' f_i (the consensus gains)
    repulsion: np.ndarray
    outcome: Outcome  # arrays (1,), as ``fly`` returns them

    @property
    def positions(self) -> np.ndarray:
        """Every drone (T, 1 + n, 2) m, the leader first."""
        return np.concatenate([self.leader[:, None], self.followers], axis=1)


class _Tape:
    """A vehicle model that keeps the states its ``step`` returns (and the first state given),
    leader and followers apart; every other attribute is the model's own."""

    def __init__(self, model: FixedWing | PointMass) -> None:
        self.model = model
        self.leader: list[np.ndarray] = []
        self.followers: list[np.ndarray] = []

    def __getattr__(self, name: str):
        return getattr(self.model, name)

    def step(self, x: np.ndarray, v: np.ndarray, u: np.ndarray, dt: float
             ) -> tuple[np.ndarray, np.ndarray]:
        x_new, v_new = self.model.step(x, v, u, dt)
        tape = self.leader if np.ndim(x) == 2 else self.followers
        if not tape:
            tape.append(np.array(x[0], dtype=np.float64))
        tape.append(np.array(x_new[0], dtype=np.float64))
        return x_new, v_new


def trace_episode(policy: Policy, scenario_name: str = "random", seed: int = 0,
                  vehicle_name: str = "fixed-wing",
                  gains: consensus.ConsensusGains | None = None) -> EpisodeTrace:
    """Fly and keep one episode of ``scenario_name`` from ``seed`` (see the module docstring)."""
    gains = gains or consensus.ConsensusGains()
    tape = _Tape(vehicle(vehicle_name))
    fleet = LeaderFleet(1, scenario(scenario_name), tape)  # type: ignore[arg-type]
    formation = consensus.diamond()
    outcome = fly(fleet, policy, seed, formation, gains)
    offs = consensus.offsets(formation)
    leader, followers = np.array(tape.leader), np.array(tape.followers)
    cfg, w = fleet.cfg, fleet.worlds
    centers, radii = w.centers[0], w.radii[0]
    c_t = np.broadcast_to(centers, (len(leader), *centers.shape))  # (T, M, 2)
    r_t = np.broadcast_to(radii, (len(leader), *radii.shape))
    rep_leader = apf.circle_repulsion(leader[:, None], c_t, r_t + cfg.body_radius_m, cfg.k_rep,
                                      cfg.sensor_range_m)
    everyone = np.concatenate([leader[:, None], followers], axis=1)
    rep_followers = (apf.neighbour_repulsion(everyone, gains.k_rep, gains.safety_radius_m)[:, 1:]
                     + apf.circle_repulsion(followers, c_t, r_t, gains.k_rep,
                                            gains.obstacle_radius_m))
    return EpisodeTrace(
        scenario=scenario_name, seed=seed, dt_s=cfg.dt, t_s=np.arange(len(leader)) * cfg.dt,
        leader=leader, followers=followers, slots=leader[:, None] + offs,
        goal=w.goal[0].copy(), goal_radius_m=cfg.goal_radius_m, centers=centers.copy(),
        radii=radii.copy(), repulsion=np.concatenate([rep_leader, rep_followers], 1),
        outcome=outcome)
