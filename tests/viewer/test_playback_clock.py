"""Playback clock and frame sources."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from planner.recording import DroneState
from server.viewer.sources import LiveSource, PlaybackClock, RecordingSource
from tests.viewer.shows import ring_show


def test_clock_plays_at_speed_and_pauses_at_the_end():
    clock = PlaybackClock(np.arange(101) * 0.04)  # 0 .. 4 s
    assert not clock.playing and clock.frame == 0  # nothing plays before someone looks
    clock.advance(1.0)
    assert clock.t_s == 0.0
    clock.play()
    clock.set_speed(2.0)
    clock.advance(0.5)
    assert clock.t_s == pytest.approx(1.0) and clock.frame == 25
    clock.advance(10.0)
    assert clock.t_s == pytest.approx(4.0) and not clock.playing
    clock.toggle()  # play again from the start
    assert clock.playing and clock.t_s == 0.0


def test_clock_steps_frames_seeks_and_rejects_bad_speeds():
    clock = PlaybackClock(np.arange(10) * 0.1)
    clock.seek(0.55)
    assert clock.frame == 5
    clock.step(1)
    assert not clock.playing and clock.frame == 6 and clock.t_s == pytest.approx(0.6)
    clock.step(-100)
    assert clock.frame == 0
    clock.seek(50)
    assert clock.t_s == pytest.approx(0.9)
    for bad in (0.1, 9.0):
        with pytest.raises(ValueError, match="playback speed"):
            clock.set_speed(bad)


def test_recording_source_gives_the_sample_and_its_trail():
    rec = ring_show(n=4, samples=50)
    src = RecordingSource(rec)
    src.clock.seek(rec.t[30])
    f = src.current(0.0)
    assert f.key == 30
    np.testing.assert_array_equal(f.pos, rec.pos[30])
    hist = src.history(5, 2)
    np.testing.assert_array_equal(hist, rec.pos[[22, 24, 26, 28, 30]])


def test_live_source_copies_frames_estimates_speed_and_keeps_history():
    src = LiveSource(2, history_frames=4)
    assert src.current(0.0) is None
    pos = np.zeros((2, 3), np.float32)
    for k in range(6):
        pos[:, 0] = k
        src.push(SimpleNamespace(t_s=k * 0.5, pos=pos, led=np.zeros((2, 3), np.uint8),
                                 state=np.full(2, DroneState.FLYING, np.uint8)))
    pos[:] = 99.0  # the engine reusing its buffer must not change what was pushed
    f = src.current(0.0)
    assert f.key == 6 and f.pos[0, 0] == 5.0
    np.testing.assert_allclose(f.vel[:, 0], 2.0)  # 1 m per 0.5 s
    assert src.history(4, 1)[:, 0, 0].tolist() == [2.0, 3.0, 4.0, 5.0]
    assert src.history(2, 2)[:, 0, 0].tolist() == [3.0, 5.0]
    with pytest.raises(ValueError, match="opened for 2 drones"):
        src.push(SimpleNamespace(t_s=9.0, pos=np.zeros((3, 3)), led=np.zeros((3, 3)),
                                 state=np.zeros(3)))
