"""The Plan type (sampling, limits, JSON, LEDs, script) and the staged method."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from planner.collision import pairwise_closest_approach
from planner.limits import DroneLimits
from planner.recording import DroneState
from planner.trajectories import (
    Plan,
    concatenate,
    flight_plan,
    ground_grid,
    plan_transition,
    staged,
)
from planner.trajectories import straight_synchronized as capt
from planner.trajectories.script import script_text, speed_for_duration, write_script
from planner.trajectories.staged import move_conflicts, segment_point_pairs


def _two_segment_plan() -> Plan:
    positions = np.array([[[0, 0, 0], [0, 0, 5], [4, 0, 5]],
                          [[2, 0, 0], [2, 0, 5], [2, 4, 5]]], dtype=float)
    return Plan(times=[0.0, 4.0, 8.0], positions=positions,
                led_times=[0.0, 4.0], led_colors=[[[255, 0, 0]] * 2, [[0, 0, 255]] * 2],
                led_effects=("solid", "pulse"), targets=positions[:, -1], method="test")


def test_sample_hits_waypoints_exactly_and_velocity_is_the_derivative():
    plan = _two_segment_plan()
    rec = plan.sample(100)
    assert rec.t[0] == 0.0 and rec.t[-1] == 8.0
    for k, t in enumerate(plan.times):
        i = int(np.argmin(np.abs(rec.t - t)))
        np.testing.assert_allclose(rec.pos[i], plan.positions[:, k], atol=1e-5)
    numeric = np.gradient(rec.pos.astype(np.float64), rec.t, axis=0)
    np.testing.assert_allclose(rec.vel[1:-1], numeric[1:-1], atol=2e-3)
    np.testing.assert_allclose(rec.targets, plan.targets)
    assert rec.meta["sample_rate_hz"] == 100.0


def test_states_and_leds_follow_the_plan():
    plan = _two_segment_plan()
    rec = plan.to_recording()
    assert rec.state[0, 0] == DroneState.LANDED
    mid_climb = np.searchsorted(rec.t, 2.0)
    assert np.all(rec.state[mid_climb] == DroneState.TAKING_OFF)
    assert np.all(rec.state[-1] == DroneState.FLYING)
    assert tuple(rec.led[1, 0]) == (255, 0, 0)
    assert tuple(rec.led[-1, 1]) == (0, 0, 255)


@pytest.mark.parametrize("effect", ["solid", "blink", "pulse", "rainbow"])
def test_led_effects_are_shown_as_the_simulator_shows_them(effect):
    from server.sim.recorder import LedState

    plan = Plan(times=[0.0, 3.0], positions=np.zeros((2, 2, 3)), led_times=[0.5],
                led_colors=[[[200, 100, 0], [0, 50, 250]]], led_effects=(effect,))
    sim = LedState(2)
    for i, rgb in enumerate(([200, 100, 0], [0, 50, 250])):
        sim.set(i, tuple(rgb), effect, 1.0, 0.5)
    times = np.linspace(0.5, 3.0, 37)
    expected = np.stack([sim.shown(t) for t in times])
    np.testing.assert_array_equal(plan.leds_at(times), expected)


def test_a_keyframe_may_give_each_drone_its_own_effect():
    from server.sim.recorder import LedState

    colors = [[200, 100, 0], [0, 50, 250], [90, 90, 90]]
    plan = Plan(times=[0.0, 3.0], positions=np.zeros((3, 2, 3)), led_times=[0.0, 0.5],
                led_colors=[colors, colors], led_effects=(("pulse",) * 3,
                                                          ("blink", "solid", "rainbow")))
    assert plan.led_effects == ("pulse", ("blink", "solid", "rainbow"))  # one for all: a name
    assert plan.effect_codes().tolist() == [[2, 2, 2], [1, 0, 3]]
    sim = LedState(3)
    for i, (rgb, effect) in enumerate(zip(colors, ("blink", "solid", "rainbow"), strict=True)):
        sim.set(i, tuple(rgb), effect, 1.0, 0.5)
    times = np.linspace(0.5, 3.0, 37)
    np.testing.assert_array_equal(plan.leds_at(times), np.stack([sim.shown(t) for t in times]))
    swapped = plan.permuted(np.array([2, 0, 1]))
    assert swapped.led_effects[1] == ("rainbow", "blink", "solid")
    with pytest.raises(ValueError, match="2 per-drone effects for 3 drones"):
        Plan(times=[0, 1], positions=np.zeros((3, 2, 3)), led_times=[0],
             led_colors=[colors], led_effects=(("blink", "solid"),))
    with pytest.raises(ValueError, match="LED effect 'sparkle'"):
        Plan(times=[0, 1], positions=np.zeros((3, 2, 3)), led_times=[0],
             led_colors=[colors], led_effects=(("blink", "solid", "sparkle"),))


def test_per_drone_effects_round_trip_and_old_plan_json_still_loads(tmp_path):
    old = {"format": "showlab-plan", "version": 1, "method": "old", "times": [0.0, 1.0],
           "positions": [[[0, 0, 0], [0, 0, 0]], [[2, 0, 0], [2, 0, 0]]],
           "scalings": ["min_jerk"], "targets": None, "meta": {},
           "leds": {"times": [0.0], "colors": [[[1, 2, 3], [4, 5, 6]]], "effects": ["pulse"]}}
    plan = Plan.from_json_dict(old)            # a plan JSON from before per-drone effects
    assert plan.led_effects == ("pulse",) and plan.effect_codes().tolist() == [[2, 2]]
    assert plan.to_json_dict()["leds"]["effects"] == ["pulse"]   # written as it was
    mixed = plan.with_leds(np.array([0.0, 0.5]), np.repeat(plan.led_colors, 2, axis=0),
                           ("pulse", ("blink", "solid")))
    assert mixed.to_json_dict()["leds"]["effects"] == ["pulse", ["blink", "solid"]]
    back = Plan.load(mixed.save(tmp_path / "plan.json"))
    assert back.led_effects == mixed.led_effects
    np.testing.assert_array_equal(back.leds_at(np.linspace(0, 1, 11)),
                                  mixed.leds_at(np.linspace(0, 1, 11)))


def test_the_script_sets_each_drones_own_effect():
    starts = ground_grid(2) + [0, 0, 10]
    plan = capt(starts, starts + [0, 3, 0])
    n = plan.n_drones
    plan = plan.with_leds(np.array([plan.times[0]]), np.full((1, n, 3), 200),
                          (("blink",) + ("solid",) * (n - 1),))
    text = script_text(flight_plan(plan))
    assert "drones[0].set_led(200, 200, 200, effect='blink')" in text
    assert "drones[1].set_led(200, 200, 200)\n" in text


def test_too_fast_a_segment_is_refused_naming_drone_and_segment():
    positions = np.array([[[0, 0, 10], [100, 0, 10]], [[0, 5, 10], [1, 5, 10]]], dtype=float)
    with pytest.raises(ValueError, match=r"drone 0, segment 0: horizontal speed"):
        Plan(times=[0, 5], positions=positions)
    climb = np.array([[[0, 0, 0], [0, 0, 30]]], dtype=float)
    with pytest.raises(ValueError, match=r"climb speed"):
        Plan(times=[0, 10], positions=climb)
    slow = DroneLimits(max_accel_mps2=0.1)
    with pytest.raises(ValueError, match=r"acceleration"):
        Plan(times=[0, 10], positions=np.array([[[0, 0, 10], [3, 0, 10]]]), limits=slow)


def test_bad_shapes_and_times_are_refused():
    with pytest.raises(ValueError, match="strictly increasing"):
        Plan(times=[0, 0], positions=np.zeros((1, 2, 3)))
    with pytest.raises(ValueError, match="shape"):
        Plan(times=[0, 1, 2], positions=np.zeros((1, 2, 3)))
    with pytest.raises(ValueError, match="LED effect"):
        Plan(times=[0, 1], positions=np.zeros((1, 2, 3)), led_times=[0],
             led_colors=[[[1, 2, 3]]], led_effects=("sparkle",))


def test_json_round_trip_is_lossless(tmp_path):
    plan = _two_segment_plan()
    plan.meta = {"note": "x"}
    back = Plan.load(plan.save(tmp_path / "plan.json"))
    for name in ("times", "positions", "led_times", "led_colors", "targets"):
        np.testing.assert_array_equal(getattr(back, name), getattr(plan, name))
    assert back.scalings == plan.scalings and back.led_effects == plan.led_effects
    assert back.method == "test" and back.meta == {"note": "x"} and back.limits == plan.limits
    assert Plan.from_json_dict(json.loads(json.dumps(plan.to_json_dict()))).n_drones == 2
    (tmp_path / "bad.json").write_text('{"format": "other"}')
    with pytest.raises(ValueError, match="not a Showlab plan"):
        Plan.load(tmp_path / "bad.json")


def test_concatenate_joins_in_time_and_refuses_gaps():
    a = capt(np.array([[0.0, 0, 10], [3, 0, 10]]), np.array([[0.0, 5, 10], [3, 5, 10]]),
             assignment="given")
    b = capt(a.ends, np.array([[0.0, 5, 15], [3, 5, 15]]), assignment="given")
    both = concatenate([a, b])
    assert both.duration_s == pytest.approx(a.duration_s + b.duration_s)
    np.testing.assert_allclose(both.ends, b.ends)
    with pytest.raises(ValueError, match="does not begin where"):
        concatenate([a, a])


def test_ground_grid_is_the_simulators_home_grid():
    from server.sim.config import EngineConfig

    for n in (1, 7, 16, 30):
        np.testing.assert_allclose(ground_grid(n), EngineConfig(n_drones=n).home_positions())


def test_home_grid_is_off_the_warning_distance_and_wide_enough_for_a_capt_takeoff():
    from planner.ground import HOME_SPACING_M
    from planner.limits import ScoringParams
    from planner.risk import required_separation_m

    assert HOME_SPACING_M > ScoringParams().warning_distance_m
    # CAPT between the home grid and any set at least as wide keeps what the scoring needs.
    assert HOME_SPACING_M / np.sqrt(2.0) > required_separation_m()


def test_speed_for_duration_inverts_the_simulators_trapezoid():
    from planner.profiles import segment_duration

    lengths = np.array([0.5, 3.0, 12.0])
    v = speed_for_duration(lengths, 6.0, 4.0)
    np.testing.assert_allclose(segment_duration(lengths, v, 4.0), 6.0)
    with pytest.raises(ValueError, match="cannot be flown"):
        speed_for_duration(np.array([100.0]), 1.0, 4.0)


def test_write_script_wraps_an_airborne_plan_and_compiles(tmp_path):
    starts = ground_grid(4) + [0, 0, 10]
    plan = capt(starts, starts[::-1] + [0, 3, 2])
    path = write_script(plan, tmp_path / "show.py")
    text = path.read_text()
    compile(text, str(path), "exec")
    assert text.count(".takeoff(") == 4 and text.count(".land()") == 4
    assert "from client_api import connect, current_show, parallel, sleep" in text
    flight = flight_plan(plan)
    assert np.all(flight.starts[:, 2] == 0) and np.all(flight.ends[:, 2] == 0)
    # Every segment starts on the plan's schedule (a still one is only the wait).
    for t in flight.times[1:-2]:
        assert f"until({t:.4f})" in text
    with pytest.raises(ValueError, match="takes off from the ground"):
        script_text(plan)


# ---------------------------------------------------------------- staged
def _crossing_case():
    """Four drones in two crossing pairs whose straight lines meet at the same moment."""
    starts = np.array([[-6.0, 0, 10], [0, -6, 10], [20, 0, 10], [26, 6, 10]])
    goals = np.array([[6.0, 0, 10], [0, 6, 10], [26, 0, 10], [20, 6, 10]])
    return starts, goals


def test_segment_point_pairs_and_move_conflicts_are_exact():
    p0 = np.array([[0.0, 0, 0], [0, 5, 0]])
    p1 = np.array([[10.0, 0, 0], [0, 5, 0]])
    seg, pt = segment_point_pairs(p0, p1, np.array([[5.0, 0.9, 0], [5.0, 1.1, 0]]), 1.0)
    assert seg.tolist() == [0] and pt.tolist() == [0]
    i, j = move_conflicts(np.array([[0.0, 0, 0], [10, 0.5, 0]]),
                          np.array([[10.0, 0, 0], [0, 0.5, 0]]), 1.0)
    assert (i.tolist(), j.tolist()) == ([0], [1])


def test_staged_separates_crossing_drones_that_collide_on_straight_lines():
    starts, goals = _crossing_case()
    straight = capt(starts, goals, assignment="given")
    assert pairwise_closest_approach(straight.times, straight.positions.transpose(1, 0, 2),
                                     1.0).min_separation_m < 0.1
    plan = staged(starts, goals, assignment="given", d_safe_m=1.0)
    rec = plan.sample(200)
    found = pairwise_closest_approach(rec.t, rec.pos, 1.0)
    assert len(found) == 0 and found.min_separation_m >= 1.0
    np.testing.assert_allclose(rec.pos[-1], goals, atol=1e-4)
    assert len(set(plan.meta["group"])) >= 2


def test_staged_parks_drones_that_block_each_other_in_every_order():
    # Each drone's goal is on the other's line: no order of groups works on the flat.
    starts = np.array([[0.0, 0, 10], [10, 0, 10]])
    goals = np.array([[12.0, 0, 10], [-2, 0, 10]])
    plan = staged(starts, goals, assignment="given", d_safe_m=1.0)
    assert plan.meta["parked"]
    rec = plan.sample(100)
    assert pairwise_closest_approach(rec.t, rec.pos, 1.0).min_separation_m >= 1.0 - 1e-5
    np.testing.assert_allclose(rec.pos[-1], goals, atol=1e-4)
    assert rec.pos[:, :, 2].max() > 10.0 + 1.0


def test_staged_on_random_formations_keeps_d_safe():
    rng = np.random.default_rng(11)
    starts = ground_grid(25, 2.5) + [0, 0, 10]
    goals = starts[rng.permutation(25)] + rng.uniform(-0.2, 0.2, (25, 3))
    plan = staged(starts, goals, assignment="given", d_safe_m=1.0)
    rec = plan.sample(50)
    assert pairwise_closest_approach(rec.t, rec.pos, 1.0).min_separation_m >= 1.0 - 1e-5
    assert plan.meta["min_separation_m"] >= 1.0 - 1e-9
    np.testing.assert_allclose(rec.pos[-1], goals, atol=1e-4)


@st.composite
def _spaced_sets(draw, spacing: float = 2.5):
    """Start and goal sets on jittered lattices, each pair at least ``spacing`` - 0.6 m apart."""
    n = draw(st.integers(2, 12))
    lattice = np.array([[x, y, z] for x in range(4) for y in range(4) for z in range(2)], float)
    pick = [draw(st.permutations(range(len(lattice))))[:n] for _ in range(2)]
    jitter = draw(arrays(np.float64, (2, n, 3), elements=st.floats(-0.3, 0.3)))
    starts = lattice[pick[0]] * spacing + jitter[0] + [0, 0, 5]
    goals = lattice[pick[1]] * spacing + jitter[1] + [4, 3, 6]
    return starts, goals


@settings(max_examples=40, deadline=None)
@given(_spaced_sets())
def test_staged_keeps_d_safe_or_says_why(sets):
    starts, goals = sets
    try:
        plan = staged(starts, goals, d_safe_m=1.0)
    except ValueError as exc:
        assert "staged:" in str(exc)
        return
    rec = plan.sample(25)
    assert pairwise_closest_approach(rec.t, rec.pos, 1.0).min_separation_m >= 1.0 - 1e-4
    np.testing.assert_allclose(rec.pos[-1], plan.targets, atol=1e-4)


@pytest.mark.parametrize("method", ["capt", "staged", "astar", "genetic"])
def test_every_method_flies_within_the_limits_from_start_to_goal(method):
    limits = DroneLimits(max_speed_horizontal_mps=5.0, max_speed_up_mps=2.0,
                         max_speed_down_mps=1.5, max_accel_mps2=2.5)
    starts = ground_grid(9, 2.5) + [0, 0, 5]
    goals = starts + [1.0, 2.0, 3.0]
    options = {"generations": 5, "population": 8} if method == "genetic" else {}
    plan = plan_transition(method, starts, goals, limits, assignment="given", **options)
    rec = plan.sample(500)
    np.testing.assert_allclose(rec.pos[0], starts, atol=1e-4)
    np.testing.assert_allclose(rec.pos[-1], goals, atol=1e-4)
    vel = rec.vel.astype(np.float64)
    acc = np.diff(vel, axis=0) / np.diff(rec.t)[:, None, None]
    tol = 1 + 1e-3
    assert np.hypot(vel[..., 0], vel[..., 1]).max() <= limits.max_speed_horizontal_mps * tol
    assert vel[..., 2].max() <= limits.max_speed_up_mps * tol
    assert -vel[..., 2].min() <= limits.max_speed_down_mps * tol
    assert np.linalg.norm(acc, axis=2).max() <= limits.max_accel_mps2 * 1.01


@pytest.mark.parametrize("method", ["capt", "staged", "astar", "genetic"])
def test_drones_without_a_target_hold_or_land_as_asked(method):
    starts = np.array([[0.0, 0.0, 10.0], [4.0, 0.0, 10.0], [8.0, 0.0, 10.0]])
    goals = np.array([[0.0, 4.0, 12.0], [4.0, 4.0, 12.0]])
    options = {"generations": 3, "population": 6} if method == "genetic" else {}
    for extra, z_end in (("hold", 10.0), ("land", 0.0)):
        plan = plan_transition(method, starts, goals, extra=extra, **options)
        spare = plan.meta["goal_of"].index(-1)
        assert plan.positions[spare, -1] == pytest.approx([*starts[spare, :2], z_end])
