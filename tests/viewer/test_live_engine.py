"""The live view attached to the real simulator through ``Engine.add_frame_listener``."""

from __future__ import annotations

import time

import numpy as np
import pytest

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


def test_live_view_draws_the_shows_obstacles_and_moves_the_moving_ones_with_show_time():
    from planner.obstacles import Cylinder, Sphere, Waypoint

    tower = Cylinder(name="tower", centre_m=(20.0, 0.0), radius_m=1.0, height_m=8.0)
    balloon = Sphere(name="balloon", centre_m=(-20.0, 0.0, 12.0), radius_m=1.0,
                     path=(Waypoint(t_s=0.0, offset_m=(0.0, 0.0, 0.0)),
                           Waypoint(t_s=2.0, offset_m=(4.0, 0.0, 0.0))))
    show = Show.local(n_drones=2, seed=1, fidelity="kinematic", obstacles=[tower, balloon])
    engine = show.transport.engine
    live = LiveView(show.n_drones, port=0, obstacles=engine.config.world_obstacles)
    try:
        layer = live.session.scene.obstacles
        assert [n.name for n in layer.nodes] == ["/obstacles/0", "/obstacles/1"]
        engine.add_frame_listener(live.on_frame)
        show.sleep(1.0)  # show time 1 s: the balloon is half way
        live.session.render_now()
        t_s = live.session.source.current(0.0).t_s
        assert 0.5 < t_s <= engine.time_s
        assert layer.nodes[1].position == pytest.approx((-20.0 + 2.0 * t_s, 0.0, 12.0))
        assert layer.nodes[0].position == pytest.approx((20.0, 0.0, 0.0))
        show.finish()
    finally:
        live.close()
