"""The leader fleet (numpy): rewards as the seeds give them, continuous contact, seeding."""

import numpy as np

from control.learn.fleet import LeaderFleet, segment_clearance
from control.learn.policies import apf_leader
from control.learn.scenarios import SCENARIOS


def _fleet(k=4):
    f = LeaderFleet(k, SCENARIOS["random"])
    f.reset(np.random.default_rng(0))
    return f


def test_a_step_that_jumps_through_an_obstacle_is_a_collision():
    f = _fleet(1)
    f.worlds.centers[0] = [[4.0, 0.0]] * f.scenario.count      # a 0.5 m circle on the path
    f.worlds.radii[0] = 0.5
    f.heading[0], f.v[0] = 0.0, [16.0, 0.0]
    f.worlds.goal[0] = [400.0, 0.0]
    _, reward, term, _, info = f.step(np.zeros(1))
    assert f.x[0, 0] > 4.5 + f.cfg.body_radius_m                # ended beyond its reach
    assert info["collision"][0] and term[0]
    assert reward[0] < -f.cfg.end_reward / 2


def test_segment_clearance_by_hand():
    d = segment_clearance(np.array([[0.0, 0.0]]), np.array([[10.0, 0.0]]),
                          np.array([[[5.0, 3.0], [-4.0, 3.0]]]))
    np.testing.assert_allclose(d, [[3.0, 5.0]])


def test_heading_and_action_rewards_follow_the_seeds():
    f = _fleet(1)
    f.worlds.centers[0] = 1e4                                  # nothing near: F_rep = 0
    f.worlds.goal[0] = [0.0, 400.0]                            # 90° to the left
    f.heading[0], f.v[0] = 0.0, [8.0, 0.0]
    d_old = f.d[0] = 400.0
    _, reward, *_ = f.step(np.array([1.0]))
    err = np.pi / 2
    r_a = -(1.0 - 0.5)
    r_r = np.exp(-f.d[0] / 200) + (d_old - f.d[0]) / f.cfg.dt / 5
    assert reward[0] == np.float64(r_a + (-2 * err + 0.4) + r_r)


def test_same_seed_same_worlds_and_apf_reaches_most_goals():
    a, b = _fleet(64), _fleet(64)
    np.testing.assert_array_equal(a.worlds.centers, b.worlds.centers)
    done, success = np.zeros(64, bool), np.zeros(64, bool)
    obs = a.observe()
    while not done.all():
        obs, _, term, trunc, info = a.step(apf_leader(obs))
        success |= info["success"] & ~done
        done |= term | trunc
    assert success.mean() > 0.6
