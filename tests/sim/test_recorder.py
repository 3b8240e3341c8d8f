"""Recording: LED effects as shown, chunked sampling, and the .npz round trip."""

from __future__ import annotations

import numpy as np
import pytest

from client_api.protocol import Phase, SetLed, Takeoff
from planner.leds import hue_to_rgb
from planner.recording import DroneState, Recording
from server.sim.config import EngineConfig, LinkConfig
from server.sim.engine import Engine
from server.sim.recorder import LARGE_ARRAY_MIN_BYTES, LedState, Recorder, large_array


def test_led_effects_show_the_documented_colours():
    leds = LedState(4)
    leds.set(0, (200, 100, 0), "solid", 1.0, t_s=0.0)
    leds.set(1, (200, 100, 0), "blink", 2.0, t_s=1.0)
    leds.set(2, (200, 100, 0), "pulse", 2.0, t_s=1.0)
    leds.set(3, (0, 0, 128), "rainbow", 3.0, t_s=0.0)
    at = {t: leds.shown(t) for t in (1.0, 1.5, 2.5, 0.0 + 1.0, 2.0)}
    assert at[1.5][0].tolist() == [200, 100, 0]
    assert at[1.5][1].tolist() == [200, 100, 0] and at[2.5][1].tolist() == [0, 0, 0]
    assert at[1.0][2].tolist() == [200, 100, 0]  # pulse starts bright
    assert at[1.5][2].tolist() == [100, 50, 0]  # a quarter period: half
    assert at[2.0][2].tolist() == [0, 0, 0]  # half a period: dark
    assert leds.shown(0.0)[3].tolist() == [128, 0, 0]  # hue 0: red at the colour's brightness
    assert leds.shown(1.0)[3].tolist() == [0, 128, 0]  # a third: green
    assert leds.shown(2.0)[3].tolist() == [0, 0, 128]  # two thirds: blue
    leds.off[0] = True
    assert leds.shown(1.5)[0].tolist() == [0, 0, 0]


def test_hue_to_rgb_is_saturated_and_continuous():
    hue = np.linspace(0, 1, 601, endpoint=False)
    rgb = hue_to_rgb(hue)
    assert np.allclose(rgb.max(axis=1), 1.0) and np.allclose(rgb.min(axis=1), 0.0)
    assert np.abs(np.diff(rgb, axis=0)).max() <= 6.0 / 601 + 1e-12


def test_recorder_grows_in_chunks_and_keeps_every_sample():
    rec = Recorder(n=2, rate_hz=10.0, chunk=4)
    for k in range(10):
        pos = np.full((2, 3), float(k))
        rec.sample(k / 10, pos, -pos, np.full((2, 3), k, np.uint8), np.array([k % 6, 0]))
    out = rec.recording(events=[], meta={"x": 1}, link={})
    assert out.n_samples == 10 and out.meta == {"x": 1, "sample_rate_hz": 10.0}
    assert out.pos[:, 0, 0].tolist() == list(range(10))
    assert out.vel.dtype == np.float32 and out.vel[7, 1, 2] == -7.0
    assert out.state[:, 0].tolist() == [k % 6 for k in range(10)]


def test_blinking_led_is_recorded_frame_by_frame_as_shown():
    e = Engine(EngineConfig(n_drones=2, fidelity="kinematic"))
    s = e.submit(SetLed(drone=1, r=0, g=255, b=0, effect="blink", period_s=0.4))
    e.run_until(lambda: e.status(s.seq).phase == Phase.DONE, timeout_s=1)
    e.advance(4.0)
    rec = e.finish()
    since = [ev.t_s for ev in rec.events if ev.kind == "command_delivered"][0]
    later = rec.t > since
    on = rec.led[later, 1, 1] == 255
    assert on.mean() == pytest.approx(0.5, abs=0.05)
    expect = np.mod(rec.t[later] - since, 0.4) < 0.2
    assert np.array_equal(on, expect)
    assert np.all(rec.led[:, 0] == 0)  # the other drone was never lit


def test_engine_recording_round_trips_through_npz(tmp_path):
    e = Engine(EngineConfig(n_drones=5, seed=2, fidelity="kinematic",
                            link=LinkConfig(loss_prob=0.2)))
    for i in range(5):
        e.submit(Takeoff(drone=i, altitude_m=1.0 + i))
        e.submit(SetLed(drone=i, r=50 * i, g=0, b=255, effect="rainbow"))
    rec = e.finish()
    assert rec.state[-1].tolist() == [DroneState.FLYING] * 5
    back = Recording.load(rec.save(tmp_path / "show.npz"))
    for name in ("t", "pos", "vel", "led", "state"):
        assert np.array_equal(getattr(rec, name), getattr(back, name)), name
    assert back.events == rec.events and back.meta == rec.meta
    assert all(np.array_equal(back.link[k], rec.link[k]) for k in rec.link)
    assert rec.sample_rate_hz == 25.0


def test_large_chunks_hold_every_sample_of_a_big_show():
    small = large_array((4, 3), np.float32)
    big = large_array((2, LARGE_ARRAY_MIN_BYTES // 12 + 1, 3), np.float32)
    assert small.shape == (4, 3) and big.shape[0] == 2 and big.dtype == np.float32
    big[1, -1] = (1.0, 2.0, 3.0)
    assert big[1, -1].tolist() == [1.0, 2.0, 3.0]
    n = 60_000  # a chunk of 3 samples of pos is 2.1 MB: mapped large array
    rec = Recorder(n, 25.0, chunk=3)
    rng = np.random.default_rng(0)
    pos = rng.normal(size=(7, n, 3))
    for k in range(7):
        rec.sample(k / 25.0, pos[k], -pos[k], np.full((n, 3), k, np.uint8),
                   np.full(n, k, np.uint8))
    out = rec.recording([], {}, {})
    np.testing.assert_array_equal(out.pos, pos.astype(np.float32))
    np.testing.assert_array_equal(out.vel, (-pos).astype(np.float32))
    assert out.led[:, 0, 0].tolist() == list(range(7)) and out.t.size == 7
