"""Monte Carlo missions (pure numpy): open space, determinism, the table files."""

import dataclasses

import numpy as np

from control import consensus
from control.learn.evaluate import evaluate, write_tables
from control.learn.fleet import LeaderFleet
from control.learn.mission import fly
from control.learn.policies import apf_leader
from control.learn.scenarios import SCENARIOS


def test_in_open_space_every_mission_succeeds_without_contact():
    empty = dataclasses.replace(SCENARIOS["random"], count=0)
    o = fly(LeaderFleet(32, empty), apf_leader, 2, consensus.diamond())
    assert o.success.all() and o.collision_free.all()
    assert np.all(o.min_obstacle_clearance_m == np.inf)
    assert np.all(o.time_s > 300 / 16)                      # ≥ 300 m at ≤ 16 m/s


def test_evaluation_is_deterministic_for_a_seed(tmp_path):
    a = evaluate({"apf": apf_leader}, ["random", "small_dense"], 20, seed=5)
    b = evaluate({"apf": apf_leader}, ["random", "small_dense"], 20, seed=5)
    c = evaluate({"apf": apf_leader}, ["random", "small_dense"], 20, seed=6)
    assert a == b and a != c
    md, csv = write_tables(a, tmp_path)
    assert md.read_text().count("\n") == 2 + 2
    assert csv.read_text().splitlines()[0].startswith(
        "policy,followers,scenario,episodes,success_%")


def test_fixed_wing_followers_hold_the_diamond_in_open_space():
    """The leader cruises below the followers' top speed, so they can close on their slots
    (at the vehicle's v_max they could only trail: 4.4 m mean error)."""
    empty = dataclasses.replace(SCENARIOS["random"], count=0)
    o = fly(LeaderFleet(64, empty), apf_leader, 1, consensus.diamond())
    assert o.formation_error_m.mean() < 2.0


def test_the_leaders_clearance_is_what_its_contact_test_sees():
    """Flown alone, the leader touched an obstacle exactly where its closest pass came within
    its body radius."""
    fleet = LeaderFleet(200, SCENARIOS["small_dense"])
    o = fly(fleet, apf_leader, 4)
    assert 0 < o.collision_free.mean() < 1
    np.testing.assert_array_equal(o.collision_free,
                                  o.leader_clearance_m > fleet.cfg.body_radius_m)


def test_the_formation_rms_weighs_large_errors_more_than_the_mean(tmp_path):
    from control.learn.evaluate import fly_all, summarize
    flown = fly_all({"apf": apf_leader}, ["random"], 20, seed=5)
    o = flown[0][3]
    assert np.all(o.formation_rms_m >= o.formation_error_m - 1e-12)
    assert np.any(o.formation_rms_m > o.formation_error_m + 0.1)
    write_tables(summarize(flown), tmp_path, flown)
    lines = (tmp_path / "episodes.csv").read_text().splitlines()
    assert len(lines) == 1 + 20 and lines[1].startswith("apf,consensus,random,0,")
