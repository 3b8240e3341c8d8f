"""Flight metrics on hand-made recordings."""

from __future__ import annotations

import numpy as np
import pytest

import planner.chunks as chunks
from planner.collision import closest_approach
from planner.envelope import envelope
from planner.limits import DroneLimits, ScoringParams
from planner.metrics import (
    EnergyModel,
    completion,
    flight_metrics,
    hotspots,
    timeline,
)
from planner.recording import DroneState
from tests.planner.test_collision import recording_from

RATE = 50.0


def polyline(points, speed_mps: float, rate_hz: float = RATE) -> np.ndarray:
    """Positions (T, 3) flying through ``points`` at constant speed, sampled at rate_hz."""
    points = np.asarray(points, float)
    legs = np.linalg.norm(np.diff(points, axis=0), axis=1)
    s = np.arange(0.0, legs.sum() + 1e-9, speed_mps / rate_hz)
    s = np.append(s[s < legs.sum()], legs.sum())
    cum = np.concatenate([[0.0], np.cumsum(legs)])
    return np.column_stack([np.interp(s, cum, points[:, k]) for k in range(3)])


def test_a_drone_flying_a_3_4_5_triangle_flies_12_m_and_the_makespan_is_its_path():
    path = polyline([[0, 0, 5], [3, 0, 5], [3, 4, 5], [0, 0, 5]], speed_mps=2.0)
    n_samples = len(path)
    pos = np.stack([path, np.tile([20.0, 0, 5], (n_samples, 1))], axis=1)
    t = np.arange(n_samples) / RATE
    m = flight_metrics(recording_from(t, pos))
    np.testing.assert_allclose(m.path_length_m, [12.0, 0.0], atol=1e-4)
    assert m.makespan_m == pytest.approx(12.0, abs=1e-4)
    assert m.total_distance_m == pytest.approx(12.0, abs=1e-4)
    assert m.mean_distance_m == pytest.approx(6.0, abs=1e-4)
    assert m.max_speed_mps == pytest.approx(2.0, rel=1e-3)
    assert m.envelope.speed_ok


def test_speed_against_the_limits_per_axis():
    limits = DroneLimits()
    t = np.arange(0, 2.0, 1 / RATE)
    for velocity, ok in (([7.9, 0, 0], True), ([9.0, 0, 0], False), ([0, 0, 2.9], True),
                         ([0, 0, 3.2], False), ([0, 0, -2.5], False)):
        pos = (np.asarray(velocity)[None] * t[:, None])[:, None, :] + [0, 0, 50]
        m = flight_metrics(recording_from(t, pos), limits)
        assert m.envelope.speed_ok is ok, velocity
        assert m.max_speed_mps == pytest.approx(np.linalg.norm(velocity), rel=1e-5)
    assert m.envelope.descent.peak == pytest.approx(2.5, rel=1e-5)


def test_max_acceleration_of_a_constant_acceleration_run():
    t = np.arange(0, 2.0 + 1e-9, 1 / RATE)
    vel = np.zeros((len(t), 1, 3))
    vel[:, 0, 0] = 3.0 * t  # 3 m/s^2
    pos = np.zeros_like(vel)
    pos[:, 0, 0] = 1.5 * t ** 2
    m = flight_metrics(recording_from(t, pos, vel=vel))
    assert m.envelope.sustained_accel.peak == pytest.approx(3.0, rel=1e-4)
    assert m.envelope.peak_accel.peak == pytest.approx(3.0, rel=1e-4)
    assert m.envelope.accel_ok
    m_fast = flight_metrics(recording_from(t, 3 * pos, vel=3 * vel))
    assert m_fast.envelope.sustained_accel.peak == pytest.approx(9.0, rel=1e-4)
    assert not m_fast.envelope.accel_ok


def test_jerk_figure_is_zero_for_constant_velocity_and_larger_for_an_abrupt_stop():
    t = np.arange(0, 4.0, 1 / RATE)
    cruise = recording_from(t, (np.array([2.0, 0, 0]) * t[:, None])[:, None] + [0, 0, 10])
    assert flight_metrics(cruise).mean_squared_jerk_integral == pytest.approx(0.0, abs=1e-6)
    x = np.minimum(t, 2.0) * 2.0
    stop = recording_from(t, np.column_stack([x, 0 * x, 0 * x + 10])[:, None])
    smooth_x = 4.0 * (10 * (t / 4) ** 3 - 15 * (t / 4) ** 4 + 6 * (t / 4) ** 5)  # min-jerk
    smooth = recording_from(t, np.column_stack([smooth_x, 0 * t, 0 * t + 10])[:, None])
    assert (flight_metrics(stop).mean_squared_jerk_integral
            > flight_metrics(smooth).mean_squared_jerk_integral > 0)


def test_energy_hover_is_hover_power_times_time_and_grows_with_distance():
    model = EnergyModel()
    duration = 60.0
    t = np.arange(0, duration + 1e-9, 1 / RATE)
    hover = np.tile([0.0, 0, 10], (len(t), 1))
    near = np.column_stack([10.0 * t / duration, 0 * t, 0 * t + 10])
    far = np.column_stack([40.0 * t / duration, 0 * t + 5, 0 * t + 10])
    pos = np.stack([hover, near, far, hover + [0, 9, -10]], axis=1)
    state = np.full((len(t), 4), DroneState.FLYING)
    state[:, 3] = DroneState.LANDED  # motors off: no energy
    m = flight_metrics(recording_from(t, pos, state=state), energy=model)
    assert m.energy_wh[0] == pytest.approx(model.hover_power_w * duration / 3600, rel=1e-6)
    assert m.energy_wh[0] < m.energy_wh[1] < m.energy_wh[2]
    assert m.energy_wh[3] == 0.0


def test_climbing_costs_energy():
    t = np.arange(0, 10.0 + 1e-9, 1 / RATE)
    up = np.column_stack([0 * t, 0 * t, 2.0 * t])
    level = np.column_stack([2.0 * t, 0 * t + 50, 0 * t])
    m = flight_metrics(recording_from(t, np.stack([up, level], axis=1)))
    assert m.energy_wh[0] > m.energy_wh[1]


def test_mission_time_runs_from_first_to_last_movement():
    t = np.arange(0, 10.0 + 1e-9, 0.1)
    x = np.clip(t - 2.0, 0.0, 3.0)  # moves from t = 2 to t = 5
    y = np.clip(t - 4.0, 0.0, 2.0)  # moves from t = 4 to t = 6
    pos = np.stack([np.column_stack([x, 0 * t, 0 * t]), np.column_stack([0 * t, y + 9, 0 * t])],
                   axis=1)
    assert flight_metrics(recording_from(t, pos)).mission_time_s == pytest.approx(4.0)


def test_crashed_samples_do_not_count_as_flying():
    t = np.arange(0, 2.0, 1 / RATE)
    z = np.where(t < 1.0, 10.0, 10.0 - 20.0 * (t - 1.0))  # falls at 20 m/s after the crash
    state = np.where(t < 1.0, DroneState.FLYING, DroneState.CRASHED)[:, None]
    m = flight_metrics(recording_from(t, np.column_stack([0 * t, 0 * t, z])[:, None],
                                      state=state))
    assert m.envelope.descent.peak < 1.0 and m.envelope.speed_ok


def test_chunked_pass_equals_a_single_chunk(monkeypatch):
    rng = np.random.default_rng(4)
    t = np.cumsum(rng.uniform(0.02, 0.05, 300))
    pos = np.cumsum(rng.normal(0, 0.05, (300, 7, 3)), axis=0)
    state = np.full((300, 7), DroneState.FLYING)
    state[:40, 2] = DroneState.LANDED
    state[250:, 5] = DroneState.CRASHED
    rec = recording_from(t, pos, state=state)
    whole = flight_metrics(rec)
    monkeypatch.setattr(chunks, "CHUNK_ELEMENTS", 7 * 11)  # 11 samples per chunk (or w + 2)
    chunked = flight_metrics(rec)
    for name in ("path_length_m", "energy_wh", "speed_max_per_sample_mps"):
        np.testing.assert_allclose(getattr(chunked, name), getattr(whole, name), rtol=1e-5)
    for name in ("mission_time_s", "mean_squared_jerk_integral"):
        assert getattr(chunked, name) == pytest.approx(getattr(whole, name), rel=1e-5)
    for one, many in zip(whole.envelope.checks, chunked.envelope.checks, strict=True):
        np.testing.assert_allclose(many.peak_per_drone, one.peak_per_drone, rtol=1e-5)
    alone = envelope(rec, DroneLimits())  # its own pass gives what the metrics' pass gives
    for one, many in zip(alone.checks, chunked.envelope.checks, strict=True):
        assert (one.key, one.allowed) == (many.key, many.allowed)
        np.testing.assert_allclose(many.peak_per_drone, one.peak_per_drone, rtol=1e-5)


def test_completion_names_the_drones_off_target_and_crashed_ones():
    t = np.array([0.0, 1.0])
    end = np.array([[0, 0, 10], [5, 0, 10], [10, 0, 10]], float)
    pos = np.stack([end, end + [[0, 0, 0], [0.4, 0, 0], [0, 0.6, 0]]])
    state = np.full((2, 3), DroneState.FLYING)
    rec = recording_from(t, pos, state=state, targets=end)
    done = completion(rec, tolerance_m=0.5)
    assert done.completed is False and done.not_completed == [2]
    np.testing.assert_allclose(done.distance_m, [0, 0.4, 0.6], atol=1e-6)
    assert completion(rec, 0.7).completed is True
    state[-1, 0] = DroneState.CRASHED
    assert completion(recording_from(t, pos, state=state, targets=end), 0.7).not_completed == [0]
    other = end + [0, 0, 5]
    assert completion(rec, 0.7, targets=other).not_completed == [0, 1, 2]
    assert completion(recording_from(t, pos), 0.5).completed is None
    with pytest.raises(ValueError, match="targets"):
        completion(rec, 0.5, targets=np.zeros((2, 3)))


def _hovering_pairs_recording():
    """Pairs (0,1) at 0.5 m, (2,3) at 1.5 m, (4,5) at 1.9 m, (6,7) at 2.5 m, hovering."""
    t = np.linspace(0, 2, 11)
    gaps = [0.5, 1.5, 1.9, 2.5]
    base = np.array([[20.0 * k, 0, 10] for k in range(4)])
    pts = np.concatenate([np.stack([b, b + [g, 0, 0]]) for b, g in zip(base, gaps, strict=True)])
    return recording_from(t, np.repeat(pts[None], len(t), axis=0))


def test_hotspots_are_the_pairs_within_the_warning_distance_riskiest_first():
    params = ScoringParams()
    rec = _hovering_pairs_recording()
    spots = hotspots(closest_approach(rec, params.warning_distance_m), params)
    assert [(h.i, h.j) for h in spots] == [(0, 1), (2, 3), (4, 5)]
    assert [h.severity for h in spots] == ["below_d_safe", "below_warning", "below_warning"]
    assert [h.distance_m for h in spots] == pytest.approx([0.5, 1.5, 1.9], abs=1e-5)  # float32
    assert spots[0].p_coll == 1.0 and spots[0].p_coll > spots[1].p_coll > spots[2].p_coll
    assert spots[0].place_m == pytest.approx((0.25, 0.0, 10.0), abs=1e-6)
    assert len(hotspots(closest_approach(rec, 2.0), params, limit=2)) == 2


def test_hotspots_are_ordered_by_class_collisions_first_and_parked_pairs_are_none():
    # (0, 1) touch at 0.25 m late in the show; (2, 3) pass at 1.85 m early; (4, 5) at 0.9 m;
    # (6, 7) the simulator saw collide although their samples keep 0.4 m; (8, 9) stand
    # 0.5 m apart on the ground, motors off, the whole show.
    t = np.linspace(0, 4, 41)
    gaps = [0.25, 1.85, 0.9, 0.4, 0.5]
    base = np.array([[20.0 * k, 0, 10] for k in range(5)])
    pts = np.concatenate([np.stack([b, b + [g, 0, 0]]) for b, g in zip(base, gaps, strict=True)])
    pos = np.repeat(pts[None], len(t), axis=0)
    pos[:, 8:, 2] = 0.0
    pos[:30, 0, 0] -= 5.0  # the collision pair only meets at t = 3 s
    state = np.full((len(t), 10), DroneState.FLYING)
    state[:, 8:] = DroneState.LANDED
    rec = recording_from(t, pos, state=state)
    params = ScoringParams()
    spots = hotspots(closest_approach(rec, params.warning_distance_m), params,
                     collided=[(7, 6)])
    assert [((h.i, h.j), h.severity) for h in spots] == [
        ((0, 1), "collision"), ((6, 7), "collision"), ((4, 5), "below_d_safe"),
        ((2, 3), "below_warning")]
    assert spots[0].t_s == pytest.approx(3.0)


def test_timeline_is_downsampled_and_shows_a_dip_between_samples():
    # 2000 samples; two drones cross between samples 1000 and 1001 (2.8 m apart at both).
    n_samples = 2000
    t = np.arange(n_samples) / 25.0
    pos = np.zeros((n_samples, 2, 3))
    k = np.arange(n_samples) - 1000.5
    pos[:, 0, 0] = np.clip(k * 2.0, -60, 60)
    pos[:, 1, 1] = np.clip(k * 2.0, -60, 60)
    rec = recording_from(t, pos + [0, 0, 10])
    tl = timeline(rec, closest_approach(rec, 2.0), max_points=500)
    assert len(tl.t_s) == 500 and np.all(np.diff(tl.t_s) > 0)
    assert tl.min_separation_m.min() == pytest.approx(0.0, abs=1e-6)
    dip = int(np.argmin(tl.min_separation_m))
    assert tl.t_s[dip] <= 1000.5 / 25.0 < tl.t_s[dip + 1]
    assert tl.speed_max_mps.max() == pytest.approx(50.0, rel=1e-6)  # 2 m per 1/25 s
    assert np.all(tl.speed_p90_mps >= tl.speed_p50_mps)
