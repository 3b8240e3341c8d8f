"""The frame hub: sampled once, fanned out to any number of watchers, never waiting on one."""

from __future__ import annotations

import asyncio
import threading

import numpy as np

from server.sessions.frames import FrameHub


def publish(hub: FrameHub, t_s: float, n: int = 3):
    pos = np.full((n, 3), t_s)
    return hub.publish(t_s, pos, -pos, np.full((n, 3), 7), np.ones(n))


def test_a_frame_is_a_read_only_copy_of_the_sample():
    hub = FrameHub()
    pos = np.zeros((2, 3))
    frame = hub.publish(0.5, pos, pos, np.zeros((2, 3)), np.zeros(2))
    pos[:] = 9.0
    assert frame.pos.dtype == np.float32 and not frame.pos.any()
    assert frame.led.dtype == np.uint8 and frame.state.dtype == np.uint8
    assert not frame.pos.flags.writeable


def test_a_watcher_that_does_not_read_never_holds_the_simulator_up():
    hub = FrameHub()
    stuck = [hub.subscribe() for _ in range(50)]
    for i in range(1000):  # nobody reads: publishing does not wait
        publish(hub, i * 0.04)
    frame = stuck[0].get(timeout=0)
    assert frame.index == 999  # the newest, the skipped ones are gone
    assert stuck[0].get(timeout=0.01) is None  # nothing newer yet
    hub.close()
    assert stuck[1].get() is not None and stuck[1].get() is None  # last frame, then the end


def test_every_async_watcher_gets_the_frames_with_one_wake_up_per_event_loop():
    hub = FrameHub()
    frames_seen: list[list[int]] = []
    ready = threading.Event()
    wakes = []

    async def watch(sub):
        seen = []
        while (frame := await sub.next()) is not None:
            seen.append(frame.index)
        return seen

    async def main():
        loop = asyncio.get_running_loop()
        original = loop.call_soon_threadsafe

        def counted(*args):
            wakes.append(args)
            return original(*args)

        loop.call_soon_threadsafe = counted
        subs = [hub.subscribe() for _ in range(40)]
        tasks = [asyncio.ensure_future(watch(s)) for s in subs]
        await asyncio.sleep(0.05)
        ready.set()
        frames_seen.extend(await asyncio.gather(*tasks))

    thread = threading.Thread(target=asyncio.run, args=(main(),))
    thread.start()
    ready.wait(10)
    assert hub.subscribers == 40
    for i in range(5):
        publish(hub, i * 0.04)
        threading.Event().wait(0.05)
    hub.close()
    thread.join(10)
    assert len(frames_seen) == 40
    assert all(seen == [0, 1, 2, 3, 4] for seen in frames_seen)
    assert len(wakes) == 6  # one per frame and one for the end: not one per watcher
