"""The "APF for all" followers: the leader's APF law towards each follower's slot."""

import dataclasses

import numpy as np
import pytest

from control import apf, consensus
from control.apf_followers import ApfFollowers
from control.learn.evaluate import follower_law
from control.learn.fleet import LeaderFleet
from control.learn.mission import fly
from control.learn.policies import apf_leader
from control.learn.scenarios import SCENARIOS

GAINS = consensus.ConsensusGains()
LAW = ApfFollowers(dt=0.5, v_max=16.0)


def test_a_follower_far_behind_its_slot_flies_at_it_at_the_attractive_speed():
    # slot 100 m east of the follower, no neighbours within r_safe, no obstacles
    x = np.array([[[0.0, 0.0]]])
    v = np.array([[[0.0, 4.0]]])
    u = LAW(x, v, np.array([[100.0, -30.0]]), np.zeros((1, 2)), np.array([[0.0, 30.0]]), GAINS)
    want = np.array([min(0.1 * 100.0, 16.0), 0.0])                    # k_v d, along F_att
    np.testing.assert_allclose(u[0, 0], (want - v[0, 0]) / 0.5)


def test_on_its_slot_a_follower_asks_to_stop_whatever_the_leader_does():
    x = np.array([[[0.0, 30.0]]])
    v = np.array([[[12.0, 0.0]]])
    u = LAW(x, v, np.zeros((1, 2)), np.array([[12.0, 0.0]]), np.array([[0.0, 30.0]]), GAINS)
    np.testing.assert_allclose(u[0, 0], -v[0, 0] / 0.5)


def test_it_steers_along_attraction_plus_the_consensus_followers_repulsion():
    x = np.array([[[0.0, 0.0], [5.0, 0.0]]])                           # 5 m apart: < r_safe
    xl = np.array([[-40.0, 0.0]])
    offs = np.array([[60.0, 0.0], [65.0, 0.0]])                        # slots 20 m ahead
    centers, radii = np.array([[[0.0, 12.0]]]), np.array([[4.0]])      # 8 m clearance
    f = apf.attraction(x, xl[:, None] + offs, 0.02, 50.0) + consensus.repulsion(
        x, xl, GAINS, centers, radii)
    u = LAW(x, np.zeros_like(x), xl, np.zeros((1, 2)), offs, GAINS, centers, radii)
    assert np.all(np.abs(f[..., 1]) > 0.1)                             # repulsion bends F
    want = 0.1 * 20.0 * f / np.linalg.norm(f, axis=-1, keepdims=True)
    np.testing.assert_allclose(u, want / 0.5)


@pytest.mark.parametrize("vehicle", ["fixed-wing", "quadrotor"])
def test_in_open_space_apf_followers_trail_where_consensus_followers_hold(vehicle):
    """The seeds' contrast: without the leader's velocity, pure APF falls behind its slot."""
    from control.vehicles import vehicle as make
    empty = dataclasses.replace(SCENARIOS["random"], count=0)
    errors = {}
    for name in ("consensus", "apf"):
        fleet = LeaderFleet(16, empty, make(vehicle))
        o = fly(fleet, apf_leader, 3, consensus.diamond(), law=follower_law(name, fleet))
        errors[name] = o.formation_error_m.mean()
    assert errors["consensus"] < 5.0 < 15.0 < errors["apf"], errors


def test_an_unknown_follower_law_names_the_choices():
    with pytest.raises(ValueError, match="consensus, apf"):
        follower_law("pid", LeaderFleet(1, SCENARIOS["open"]))
