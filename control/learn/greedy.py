"""Greedy-DDPG (seeds 001/002, §2.2) on Stable-Baselines3's DDPG, plus the seeds' networks.

Only the exploration step is ours: each step draws K candidates a_k = clip(μ(s) + N_k, −1, 1)
from K independent Ornstein–Uhlenbeck processes, scores them with the critic Q(s, a_k), and
plays

    argmax_k Q   with probability ε1,
    argmin_k Q   with probability ε2(e) = ε2(0) · r^e   (e the number of finished episodes),
    a uniformly random a_k otherwise.

Replay, the TD target, the actor's deterministic policy gradient and the soft target updates
are SB3's DDPG unchanged. Networks (the seeds' Table 1): actor 5→60→80→1 (ReLU, tanh); critic
with separate 80-unit ReLU branches for the state and for the action, summed into 60 → 1.
"""

from __future__ import annotations

import numpy as np
import torch as th
from stable_baselines3 import DDPG
from stable_baselines3.common.noise import OrnsteinUhlenbeckActionNoise
from stable_baselines3.common.policies import ContinuousCritic
from stable_baselines3.td3.policies import TD3Policy
from torch import nn

#: Which rule chose an action: argmax, argmin, random candidate.
ARGMAX, ARGMIN, RANDOM = 0, 1, 2


def choose(q: np.ndarray, u: np.ndarray, pick: np.ndarray, eps1: float, eps2: float
           ) -> tuple[np.ndarray, np.ndarray]:
    """Indices (n,) into q's K candidates per row, and the rule used (ARGMAX/ARGMIN/RANDOM).

    ``q`` (n, K) the critic's scores; ``u`` (n,) uniforms in [0, 1) deciding the rule
    (u < ε1 → argmax, ε1 ≤ u < ε1 + ε2 → argmin, else random); ``pick`` (n,) uniform random
    candidate indices used by the random rule.
    """
    rule = np.where(u < eps1, ARGMAX, np.where(u < eps1 + eps2, ARGMIN, RANDOM))
    idx = np.select([rule == ARGMAX, rule == ARGMIN],
                    [np.argmax(q, axis=1), np.argmin(q, axis=1)], pick)
    return idx, rule


class BranchCritic(ContinuousCritic):
    """Q(s, a) = W3 ReLU(W2 [ReLU(S s) + ReLU(A a)]) with S, A 80 units, W2 60 units."""

    def __init__(self, *, features_dim: int, branch: int = 80, hidden: int = 60,
                 **kwargs) -> None:
        kwargs["n_critics"] = 0                  # SB3 builds no MLP of its own; ours follow
        super().__init__(features_dim=features_dim, **kwargs)
        act_dim = int(np.prod(self.action_space.shape))
        self.state_branch = nn.Sequential(nn.Linear(features_dim, branch), nn.ReLU())
        self.action_branch = nn.Sequential(nn.Linear(act_dim, branch), nn.ReLU())
        self.head = nn.Sequential(nn.Linear(branch, hidden), nn.ReLU(), nn.Linear(hidden, 1))
        self.n_critics = 1

    def _q(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        features = self.extract_features(obs, self.features_extractor)
        return self.head(self.state_branch(features) + self.action_branch(actions))

    def forward(self, obs: th.Tensor, actions: th.Tensor) -> tuple[th.Tensor, ...]:
        return (self._q(obs, actions),)

    def q1_forward(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        return self._q(obs, actions)


#: Layers whose output depends on train/eval mode; the seeds' networks have none.
MODE_DEPENDENT = (nn.modules.dropout._DropoutNd, nn.modules.batchnorm._NormBase)


class SeedPolicy(TD3Policy):
    """TD3Policy with the seeds' actor (60, 80) and ``BranchCritic``."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("net_arch", {"pi": [60, 80], "qf": []})
        super().__init__(*args, **kwargs)
        self._mode_free = not any(isinstance(m, MODE_DEPENDENT) for m in self.modules())

    def set_training_mode(self, mode: bool) -> None:
        """Only the flag when no layer depends on the mode (SB3 calls this twice per env step,
        and walking every submodule was ≈ 15 % of a training step); else SB3's walk."""
        if self._mode_free:
            self.training = mode
        else:
            super().set_training_mode(mode)

    def make_critic(self, features_extractor=None) -> ContinuousCritic:
        critic_kwargs = self._update_features_extractor(self.critic_kwargs, features_extractor)
        return BranchCritic(**critic_kwargs).to(self.device)


class GreedyDDPG(DDPG):
    """SB3 DDPG whose exploration step is the greedy candidate choice above.

    ``candidates`` K, ``eps1``, ``eps2`` (ε2(0)), ``eps2_decay`` r, ``ou_sigma`` the candidates'
    OU noise σ (θ = 0.15, dt = 1e-2, SB3's defaults). ``rule_counts`` tallies the rules played.
    """

    def __init__(self, *args, candidates: int = 10, eps1: float = 0.3, eps2: float = 0.1,
                 eps2_decay: float = 0.95, ou_sigma: float = 0.3, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        if candidates < 1 or not 0 <= eps1 + eps2 <= 1:
            raise ValueError(f"need candidates >= 1 and 0 <= eps1 + eps2 <= 1, got "
                             f"{candidates}, {eps1}, {eps2}")
        self.candidates, self.eps1, self.eps2_0, self.eps2_decay = candidates, eps1, eps2, \
            eps2_decay
        act_dim = int(np.prod(self.action_space.shape))
        shape = (self.n_envs, candidates, act_dim)
        self.candidate_noise = OrnsteinUhlenbeckActionNoise(np.zeros(shape),
                                                            ou_sigma * np.ones(shape))
        self.rule_counts = np.zeros(3, dtype=np.int64)
        self._episodes_seen = 0
        self._choice_rng = np.random.default_rng(self.seed)

    @property
    def eps2(self) -> float:
        """ε2 now: ε2(0) · r^(finished episodes)."""
        return self.eps2_0 * self.eps2_decay ** self._episode_num

    def _sample_action(self, learning_starts, action_noise=None, n_envs=1):
        if self._episode_num != self._episodes_seen:   # an episode ended: fresh OU processes
            self._episodes_seen = self._episode_num
            self.candidate_noise.reset()
        if self.num_timesteps < learning_starts:
            return super()._sample_action(learning_starts, None, n_envs)
        obs = th.as_tensor(self._last_obs, dtype=th.float32, device=self.device)
        with th.no_grad():
            mu = self.actor(obs)                                           # (n, act), [-1, 1]
            cand = th.clamp(mu[:, None, :] + th.as_tensor(
                self.candidate_noise(), dtype=th.float32, device=self.device), -1.0, 1.0)
            k = self.candidates
            q = self.critic.q1_forward(obs.repeat_interleave(k, 0),
                                       cand.reshape(n_envs * k, -1)).reshape(n_envs, k)
        rng = self._choice_rng
        idx, rule = choose(q.cpu().numpy(), rng.random(n_envs), rng.integers(0, k, n_envs),
                           self.eps1, self.eps2)
        self.rule_counts += np.bincount(rule, minlength=3)
        scaled = cand.cpu().numpy()[np.arange(n_envs), idx]
        return self.policy.unscale_action(scaled), scaled


def make(algo: str, env, seed: int, **overrides):
    """A fresh ``greedy-ddpg`` or ``ddpg`` learner on ``env`` with the seeds' defaults.

    Defaults: lr 1e-3, buffer 50 000, batch 128, γ 0.99, τ 0.001, one gradient step per env
    step; plain DDPG explores with one OU process (σ 0.3). Every keyword overrides.
    """
    th.set_num_threads(1)
    kwargs = dict(learning_rate=1e-3, buffer_size=50_000, batch_size=128, gamma=0.99,
                  tau=0.001, learning_starts=200, seed=seed, verbose=0, device="cpu")
    kwargs.update(overrides)
    if algo == "greedy-ddpg":
        return GreedyDDPG(SeedPolicy, env, **kwargs)
    if algo == "ddpg":
        act_dim = int(np.prod(env.action_space.shape))
        kwargs.setdefault("action_noise", OrnsteinUhlenbeckActionNoise(
            np.zeros(act_dim), 0.3 * np.ones(act_dim)))
        return DDPG(SeedPolicy, env, **kwargs)
    raise ValueError(f"unknown algorithm {algo!r}; choose greedy-ddpg or ddpg")
