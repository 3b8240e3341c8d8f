"""The live view attached to the real simulator through ``Engine.add_frame_listener``."""

from __future__ import annotations

import time

import numpy as np

from client_api.show import Show
from planner.report import build_report
from server.viewer.live import LiveView


def test_live_view_follows_a_simulated_show_and_keeps_it_for_playback():
    show = Show.local(n_drones=3, seed=1, fidelity="kinematic")
    live = LiveView(show.n_drones, port=0)
    try:
        show.transport.engine.add_frame_listener(live.on_frame)
        drones = [show.connect(i) for i in range(3)]
        with show.parallel():
            for d in drones:
                d.takeoff(4.0)
        start = time.perf_counter()
        recording = show.finish()
        sim_s = time.perf_counter() - start
        live.session.render_now()
        frame = live.session.source.current(0.0)
        assert frame is not None and frame.key >= recording.n_samples - 1  # every frame seen
        np.testing.assert_allclose(live.session.scene.core.points, recording.pos[-1], atol=1e-5)
        assert sim_s < 30.0
        live.switch_to_playback(recording, build_report(recording))
        live.session.render_now()
        assert not live.session.panel.time.disabled
        assert "longest flight" in live.session.panel.figures.content
    finally:
        live.close()
