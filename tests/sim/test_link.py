"""The TDMA link: slot timing, losses, retries, give-up, telemetry staleness, failsafe."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from client_api.protocol import ErrorCode, Goto, Phase, Takeoff
from planner.recording import DroneState, EventKind
from server.sim.config import EngineConfig, LinkConfig
from server.sim.engine import Engine
from server.sim.link import LossChannel, TdmaSchedule


def engine(n: int = 4, fidelity: str = "kinematic", **link: object) -> Engine:
    return Engine(EngineConfig(n_drones=n, seed=3, fidelity=fidelity, link=LinkConfig(**link)))


def test_schedule_runs_cover_each_slot_once_in_frame_order():
    sched = TdmaSchedule(n=3, slot_s=0.001)  # frame: beacon + 3 drones = 4 ms
    runs = [r for k in range(10) for r in sched.runs(k * 0.0025, (k + 1) * 0.0025)]
    slots = [(r.frame, d) for r in runs for d in range(r.first, r.stop)]
    assert slots == [(f, d) for f in range(7) for d in range(3)][:len(slots)]
    assert len(slots) == 18  # 25 ms hold 25 slots, 7 of them beacons (t = 0, 4, ..., 24 ms)
    beacons = [r.beacon_s for r in runs if r.beacon_s is not None]
    assert np.allclose(beacons, np.arange(7) * 0.004)
    assert sched.slot_time(2, 1) == pytest.approx(0.010)
    assert sched.first_slot_at_or_after(1, 0.0101) == pytest.approx(0.014)
    assert sched.first_slot_at_or_after(1, 0.010) == pytest.approx(0.010)


@pytest.mark.parametrize("submit_at_s", [0.0, 0.0123, 0.0375])
def test_command_arrives_in_its_drones_slot_after_the_latency_and_not_before(submit_at_s):
    e = engine(n=10, latency_s=0.003, slot_s=0.001)  # 11 ms frames, 20 ms steps
    e.advance(submit_at_s)
    t_submit = e.time_s
    status = e.submit(Takeoff(drone=7, altitude_m=1.0))
    expected = e.link.schedule.first_slot_at_or_after(7, t_submit) + 0.003
    while e.received_seq[7] < status.seq:
        assert e.time_s < expected + 1e-9  # it must not be on the drone earlier
        e.advance(e.dt_s)
    assert e.time_s >= expected - 1e-9
    assert e.time_s < expected + e.dt_s + 1e-9
    delivered = [ev for ev in e.events if ev.kind == EventKind.COMMAND_DELIVERED]
    assert [ev.t_s for ev in delivered] == [pytest.approx(expected)]
    assert e.run_until(lambda: e.status(status.seq).phase == Phase.DONE, timeout_s=5)
    assert e.status(status.seq).delivered_at_s == pytest.approx(expected)
    sent = [ev for ev in e.events if ev.kind == EventKind.COMMAND_SENT]
    assert [ev.t_s for ev in sent] == [pytest.approx(expected - 0.003)]


@pytest.mark.parametrize("p", [0.1, 0.3, 0.7])
def test_bernoulli_loss_rate_matches_the_setting(p):
    channel = LossChannel(LinkConfig(loss_prob=p), 1000, np.random.default_rng(1))
    lost = np.concatenate([channel.lost(slice(None)) for _ in range(200)])
    sigma = np.sqrt(p * (1 - p) / lost.size)
    assert abs(lost.mean() - p) < 5 * sigma


def _burst_lengths(lost: np.ndarray) -> np.ndarray:
    edges = np.diff(np.concatenate([[0], lost.astype(int), [0]]))
    return np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)


def test_gilbert_elliott_loss_rate_and_burst_length_match_the_settings():
    cfg = LinkConfig(loss_prob=0.2, loss_model="gilbert_elliott", burst_length_packets=8)
    channel = LossChannel(cfg, 200, np.random.default_rng(2))
    lost = np.stack([channel.lost(slice(None)) for _ in range(4000)])  # (packets, drones)
    assert lost.mean() == pytest.approx(0.2, abs=0.02)
    bursts = np.concatenate([_burst_lengths(lost[:, d]) for d in range(200)])
    assert bursts.mean() == pytest.approx(8.0, rel=0.1)
    bernoulli = LossChannel(LinkConfig(loss_prob=0.2), 200, np.random.default_rng(2))
    plain = np.stack([bernoulli.lost(slice(None)) for _ in range(4000)])
    assert _burst_lengths(plain[:, 0]).mean() < 1.5  # independent losses are not bursty


def test_retries_deliver_every_command_under_heavy_loss():
    e = engine(n=20, loss_prob=0.4, max_retries=12)
    seqs = [e.submit(Takeoff(drone=i, altitude_m=1.5)).seq for i in range(20)]
    assert e.run_until(lambda: all(e.status(s).phase == Phase.DONE for s in seqs), timeout_s=30)
    stats = e.link.statistics()
    assert stats["delivered"].tolist() == [1] * 20
    assert stats["resent"].sum() > 0
    assert np.array_equal(stats["sent"], stats["delivered"] + stats["resent"])
    assert stats["failed"].sum() == 0
    e.advance(1.0)
    assert np.all(e.fleet.pos[:, 2] == pytest.approx(1.5, abs=1e-6))
    assert 0.25 < stats["telemetry_lost"].sum() / stats["telemetry_sent"].sum() < 0.55


def test_command_fails_with_link_lost_after_the_retry_limit():
    e = engine(n=4, loss_prob=1.0, max_retries=3, failsafe_timeout_s=100.0)
    status = e.submit(Takeoff(drone=2, altitude_m=1.0))
    assert e.run_until(lambda: e.status(status.seq).phase == Phase.FAILED, timeout_s=10)
    final = e.status(status.seq)
    assert final.error.code == ErrorCode.LINK_LOST
    assert "after 4 tries" in final.error.message
    stats = e.link.statistics()
    assert stats["sent"][2] == 4 and stats["resent"][2] == 3 and stats["failed"][2] == 1
    # It gave up in the slot after the 4th try: four frames after the first one.
    assert e.time_s == pytest.approx(4 * e.link.frame_s, abs=e.dt_s + 1e-9)
    assert e.state[2] == DroneState.LANDED and e.received_seq[2] == -1
    # The plan was rolled back: the drone is not expected to be flying.
    again = e.submit(Takeoff(drone=2, altitude_m=1.0))
    assert again.phase == Phase.QUEUED


def test_queued_commands_behind_an_undeliverable_one_fail_too():
    e = engine(n=2, loss_prob=1.0, max_retries=1, failsafe_timeout_s=100.0)
    first = e.submit(Takeoff(drone=0, altitude_m=1.0))
    second = e.submit(Goto(drone=0, x_m=0.0, y_m=0.0, z_m=2.0, speed_mps=1.0))
    e.run_until(lambda: e.status(second.seq).phase == Phase.FAILED, timeout_s=5)
    assert e.status(first.seq).error.code == ErrorCode.LINK_LOST
    assert "could not be delivered" in e.status(second.seq).error.message


def test_telemetry_is_as_stale_as_the_frame_is_long():
    ages = {}
    for n in (10, 1000):
        e = engine(n=n)
        e.advance(3.0)
        ages[n] = np.array([e.telemetry(i).age_s for i in range(n)])
        frame = e.link.frame_s
        assert ages[n].max() <= frame + e.link.latency_s + 1e-9
        assert ages[n].min() >= e.link.latency_s - 1e-9
    assert e.link.frame_s == pytest.approx(1.001)
    assert ages[1000].max() > 0.9  # a student sees a report almost a second old
    assert ages[1000].mean() > 30 * ages[10].mean()


def test_telemetry_reports_the_position_at_its_slot():
    e = engine(n=1000)
    e.submit(Takeoff(drone=999, altitude_m=3.0))
    e.advance(4.0)
    t = e.telemetry(999)
    assert e.fleet.pos[999, 2] == pytest.approx(3.0)
    assert t.state in ("taking_off", "flying")
    assert t.sampled_at_s == pytest.approx(e.link.schedule.first_slot_at_or_after(
        999, e.time_s - e.link.frame_s - e.link.latency_s))
    with pytest.raises(ValueError, match="ids 0..999"):
        e.telemetry(1000)


def test_failsafe_hovers_then_lands_after_the_timeout():
    e = engine(n=2, failsafe_timeout_s=1.0, failsafe_hover_s=1.5)
    s = e.submit(Takeoff(drone=1, altitude_m=2.0))
    assert e.run_until(lambda: e.status(s.seq).phase == Phase.DONE, timeout_s=5)
    e.link.channel.set_loss_prob(1.0)
    jammed_at = e.time_s
    e.run_until(lambda: e.failsafe[1], timeout_s=3.0)
    assert e.failsafe[1] and e.state[1] == DroneState.FAILSAFE
    assert 1.0 <= e.time_s - jammed_at <= 1.0 + e.link.frame_s + 0.1 + e.dt_s
    (event,) = [ev for ev in e.events if ev.kind == EventKind.FAILSAFE]
    assert event.drones == (1,) and event.data["silent_s"] > 1.0
    e.advance(1.4)  # still hovering where it was
    assert e.fleet.pos[1, 2] == pytest.approx(2.0, abs=1e-6)
    e.advance(2.0)  # 2 m down at 2 m/s with 4 m/s^2 ramps takes 1.5 s
    assert e.fleet.pos[1, 2] == pytest.approx(0.0, abs=1e-6)
    assert e.state[1] == DroneState.LANDED and not e.armed[1]
    refused = e.submit(Takeoff(drone=1, altitude_m=1.0))
    assert refused.phase == Phase.FAILED and refused.error.code == ErrorCode.FAILSAFE
    assert e.state[0] == DroneState.LANDED  # a landed drone does not fail safe
    assert e.is_idle()


def test_failsafe_timeout_default_grows_with_the_frame():
    assert LinkConfig().failsafe_timeout(10) == 3.0
    assert LinkConfig().failsafe_timeout(1000) == pytest.approx(10 * 1.001)
    assert LinkConfig().failsafe_timeout(10_000) == pytest.approx(10 * 10.001)
    assert LinkConfig(failsafe_timeout_s=0.5).failsafe_timeout(10_000) == 0.5


def test_same_seed_same_losses_and_a_different_seed_different_ones():
    def losses(seed: int) -> np.ndarray:
        cfg = EngineConfig(n_drones=30, seed=seed, fidelity="kinematic",
                           link=LinkConfig(loss_prob=0.3, loss_model="gilbert_elliott"))
        e = Engine(cfg)
        e.advance(1.0)
        return e.link.statistics()["telemetry_lost"]

    assert np.array_equal(losses(5), losses(5))
    assert not np.array_equal(losses(5), losses(6))


def test_latency_longer_than_a_frame_still_delivers_each_command_once_in_order():
    # 1 drone: 2 ms frames, 7 ms latency: several reports are in the air at once.
    e = engine(n=1, latency_s=0.007)
    seqs = [e.submit(Takeoff(drone=0, altitude_m=1.0)).seq,
            e.submit(Goto(drone=0, x_m=1.0, y_m=0.0, z_m=1.0, speed_mps=1.0)).seq,
            e.submit(Goto(drone=0, x_m=1.0, y_m=1.0, z_m=1.0, speed_mps=1.0)).seq]
    assert e.run_until(lambda: all(e.status(s).phase == Phase.DONE for s in seqs), timeout_s=20)
    delivered = [ev.data["seq"] for ev in e.events if ev.kind == EventKind.COMMAND_DELIVERED]
    assert delivered == seqs
    assert e.fleet.pos[0] == pytest.approx([1.0, 1.0, 1.0], abs=0.05)
    times = [e.status(s).delivered_at_s for s in seqs]
    assert times == sorted(times)


def test_gilbert_elliott_reaches_high_loss_settings_with_longer_bursts():
    cfg = LinkConfig(loss_prob=0.95, loss_model="gilbert_elliott", burst_length_packets=5)
    channel = LossChannel(cfg, 100, np.random.default_rng(4))
    lost = np.stack([channel.lost(slice(None)) for _ in range(4000)])
    assert lost.mean() == pytest.approx(0.95, abs=0.01)
    channel.set_loss_prob(0.0)  # turning the loss off clears every channel at once
    assert not channel.lost(slice(None)).any()


@settings(max_examples=20, deadline=None)
@given(n=st.integers(1, 12), loss=st.sampled_from([0.0, 0.2, 0.5]),
       model=st.sampled_from(["bernoulli", "gilbert_elliott"]),
       latency_ms=st.sampled_from([0.0, 2.0, 9.0]), retries=st.integers(0, 6),
       seed=st.integers(0, 1000))
def test_every_command_ends_done_or_failed_and_reaches_its_drone_once_in_order(
        n, loss, model, latency_ms, retries, seed):
    cfg = EngineConfig(n_drones=n, seed=seed, fidelity="kinematic", time_limit_s=60.0,
                       link=LinkConfig(loss_prob=loss, loss_model=model, max_retries=retries,
                                       latency_s=latency_ms / 1000, failsafe_timeout_s=50.0))
    e = Engine(cfg)
    seqs: dict[int, list[int]] = {}
    for i in range(n):
        x, y, _ = e.home_positions[i]
        for cmd in (Takeoff(drone=i, altitude_m=2.0 + i),
                    Goto(drone=i, x_m=x, y_m=y + 1.0, z_m=2.0 + i, speed_mps=2.0)):
            status = e.submit(cmd)
            assert status.phase == Phase.QUEUED
            seqs.setdefault(i, []).append(status.seq)
    rec = e.finish()
    assert rec.meta["stopped_by"] == "idle"
    delivered = [(ev.drones[0], ev.data["seq"]) for ev in rec.events
                 if ev.kind == EventKind.COMMAND_DELIVERED]
    assert len(delivered) == len(set(delivered))  # at most once
    for i, mine in seqs.items():
        got = [s for d, s in delivered if d == i]
        assert got == sorted(got) and set(got) <= set(mine)
        for s in mine:
            final = e.status(s)
            assert final.phase in (Phase.DONE, Phase.FAILED)
            if final.phase == Phase.DONE:
                assert s in got and final.delivered_at_s <= final.done_at_s
            elif s not in got:
                assert final.error.code == ErrorCode.LINK_LOST
    if loss == 0.0:
        assert all(e.status(s).phase == Phase.DONE for mine in seqs.values() for s in mine)
    stats = rec.link
    assert np.array_equal(stats["delivered"], np.bincount([d for d, _ in delivered],
                                                          minlength=n))
