"""The Gymnasium envs and Greedy-DDPG (skipped, saying why, without the [learn] extra)."""

import tempfile

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium", reason="the [learn] extra (gymnasium) is not installed")
th = pytest.importorskip("torch", reason="the [learn] extra (torch==2.13.0) is not installed")
pytest.importorskip("stable_baselines3", reason="the [learn] extra (stable-baselines3) is absent")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from control.learn.env import LeaderEnv, LeaderVectorEnv  # noqa: E402
from control.learn.fleet import LeaderFleet  # noqa: E402
from control.learn.greedy import ARGMAX, ARGMIN, RANDOM, choose, make  # noqa: E402
from control.learn.scenarios import SCENARIOS  # noqa: E402


def test_the_leader_env_passes_gymnasiums_checker():
    check_env(LeaderEnv(), skip_render_check=True)
    check_env(LeaderEnv("small_dense"), skip_render_check=True)


def test_the_vector_env_steps_k_worlds_and_resets_ended_ones():
    env = LeaderVectorEnv(16, "random")
    obs, _ = env.reset(seed=3)
    ended = 0
    for _ in range(400):
        obs, _, term, trunc, info = env.step(np.ones((16, 1), dtype=np.float32))  # circles
        assert obs.shape == (16, 5) and env.observation_space.contains(obs)
        if "final_obs" in info:
            ended += int(info["_final_obs"].sum())
            assert np.all(env.fleet.steps[info["_final_obs"]] == 0)
    assert ended >= 16


def test_choose_plays_argmax_argmin_random_at_the_configured_rates():
    rng = np.random.default_rng(7)
    n, k = 200_000, 6
    q = rng.normal(size=(n, k))
    idx, rule = choose(q, rng.random(n), rng.integers(0, k, n), 0.3, 0.1)
    rates = np.bincount(rule, minlength=3) / n
    np.testing.assert_allclose(rates, [0.3, 0.1, 0.6], atol=0.005)   # ≈ 5 σ
    np.testing.assert_array_equal(idx[rule == ARGMAX], q[rule == ARGMAX].argmax(1))
    np.testing.assert_array_equal(idx[rule == ARGMIN], q[rule == ARGMIN].argmin(1))
    picked = np.bincount(idx[rule == RANDOM], minlength=k) / (rule == RANDOM).sum()
    np.testing.assert_allclose(picked, 1 / k, atol=0.01)


def test_greedy_ddpg_explores_through_the_critic_and_decays_eps2_per_episode():
    # no gradient steps: this checks the exploration step alone, quickly
    model = make("greedy-ddpg", LeaderEnv(), 0, learning_starts=50, candidates=5,
                 gradient_steps=0)
    assert model.eps2 == pytest.approx(0.1)
    model.learn(600)
    assert model._episode_num >= 2
    assert model.eps2 == pytest.approx(0.1 * 0.95 ** model._episode_num)
    counts = model.rule_counts
    assert counts.sum() == 600 - 50
    assert counts[ARGMAX] / counts.sum() == pytest.approx(0.3, abs=0.08)
    # the critic has the seeds' separate 80-unit state and action branches
    assert model.critic.state_branch[0].out_features == 80
    assert model.critic.action_branch[0].out_features == 80
    assert [m.out_features for m in model.actor.mu if hasattr(m, "out_features")] == [60, 80, 1]



@pytest.mark.parametrize("algo", ["greedy-ddpg", "ddpg"])
def test_training_is_deterministic_for_a_seed(algo):
    """What lets one commit reproduce a shipped policy: the same seed, the same weights."""
    def trained(seed):
        env = LeaderEnv("random")
        env.reset(seed=seed)
        model = make(algo, env, seed, learning_starts=100)
        model.learn(400)
        return th.cat([p.detach().flatten() for p in model.policy.parameters()])
    a = trained(0)
    assert th.equal(a, trained(0)) and not th.equal(a, trained(1))


def _greedy_return(model, k=32, seed=11):
    """Mean return of the deterministic policy over k seeded worlds without obstacles."""
    fleet = LeaderFleet(k, SCENARIOS["open"])
    obs = fleet.reset(np.random.default_rng(seed))
    done, total = np.zeros(k, dtype=bool), np.zeros(k)
    while not done.all():
        obs, reward, term, trunc, _ = fleet.step(model.predict(obs, deterministic=True)[0])
        total += np.where(done, 0.0, reward)
        done |= term | trunc
    return total.mean()


def test_a_short_training_run_beats_the_untrained_policy():
    """2500 steps (15–40 s here) in open space, τ raised to 0.005 so the targets follow in
    time; the untrained actor strays or times out (return ≈ −800), a trained one arrives."""
    env = LeaderEnv("open")
    env.reset(seed=0)
    model = make("greedy-ddpg", env, 0, tau=0.005, learning_starts=300)
    before = _greedy_return(model)
    model.learn(2500)
    after = _greedy_return(model)
    assert after > before + 500, (before, after)


def test_learn_train_writes_policy_curve_and_command_and_eval_loads_it(tmp_path, capsys,
                                                                      monkeypatch):
    from server.cli import main
    out = tmp_path / "run"
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "tmp"))  # SB3's default log home
    (tmp_path / "tmp").mkdir()
    assert main(["learn", "train", "leader", "--algo", "greedy-ddpg", "--episodes", "1",
                 "--scenario", "open", "--out", str(out)]) == 0
    assert "episode 1/1" in capsys.readouterr().out
    assert (out / "curve.csv").read_text().count("\n") == 2
    assert (out / "curve.png").read_bytes()[:4] == b"\x89PNG"
    assert not list((tmp_path / "tmp").glob("SB3-*"))  # no log folder left in /tmp
    assert (out / "command.txt").read_text().startswith(
        "showlab learn train leader --algo greedy-ddpg --episodes 1 --seed 0 --scenario open")
    assert main(["learn", "eval", "--policy", str(out / "leader.zip"), "--episodes", "3",
                 "--scenario", "open", "--out", str(tmp_path / "eval")]) == 0
    assert "leader.zip | consensus | open | 3 |" in capsys.readouterr().out
