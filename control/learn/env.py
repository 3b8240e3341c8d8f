"""Gymnasium faces of ``control.learn.fleet.LeaderFleet``: one world, or K as a vector env.

``LeaderEnv`` is a plain ``gymnasium.Env`` (one world; what Stable-Baselines3 trains on).
``LeaderVectorEnv`` is a ``gymnasium.vector.VectorEnv`` whose K worlds are stepped as one fleet
in one numpy call; ended worlds reset in the same step (``AutoresetMode.SAME_STEP``: the
ended world's last observation and info are in ``info["final_obs"]`` / ``info["final_info"]``).
Both are seeded through ``reset(seed=...)``.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from control.fixed_wing import FixedWing
from control.learn.fleet import OBS_DIM, LeaderConfig, LeaderFleet
from control.learn.scenarios import scenario
from control.point_mass import PointMass

OBS_SPACE = gym.spaces.Box(np.array([0, 0, -1, -1, -1], dtype=np.float32),
                           np.array([2, 1, 1, 1, 1], dtype=np.float32), (OBS_DIM,), np.float32)
ACTION_SPACE = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)


class LeaderEnv(gym.Env):
    """One leader world of scenario ``scenario_name`` (see ``control.learn.fleet``)."""

    metadata = {"render_modes": []}

    def __init__(self, scenario_name: str = "random", vehicle: FixedWing | PointMass | None = None,
                 config: LeaderConfig | None = None) -> None:
        self.fleet = LeaderFleet(1, scenario(scenario_name), vehicle, config)
        self.observation_space, self.action_space = OBS_SPACE, ACTION_SPACE

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        return self.fleet.reset(self.np_random)[0], {}

    def step(self, action):
        obs, reward, term, trunc, info = self.fleet.step(np.asarray(action, dtype=np.float64))
        return (obs[0], float(reward[0]), bool(term[0]), bool(trunc[0]),
                {key: bool(val[0]) for key, val in info.items()})


class LeaderVectorEnv(VectorEnv):
    """K leader worlds stepped together; autoreset in the same step."""

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(self, num_envs: int, scenario_name: str = "random",
                 vehicle: FixedWing | PointMass | None = None,
                 config: LeaderConfig | None = None) -> None:
        self.num_envs = num_envs
        self.fleet = LeaderFleet(num_envs, scenario(scenario_name), vehicle, config)
        self.single_observation_space, self.single_action_space = OBS_SPACE, ACTION_SPACE
        self.observation_space = batch_space(OBS_SPACE, num_envs)
        self.action_space = batch_space(ACTION_SPACE, num_envs)
        self._rng = np.random.default_rng()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        return self.fleet.reset(self._rng), {}

    def step(self, actions):
        obs, reward, term, trunc, info = self.fleet.step(np.asarray(actions).reshape(-1))
        done = term | trunc
        if done.any():
            info = {**info, "final_obs": obs.copy(), "_final_obs": done,
                    "final_info": dict(info), "_final_info": done}
            obs = self.fleet.reset(self._rng, done)
        return obs, reward, term, trunc, info
