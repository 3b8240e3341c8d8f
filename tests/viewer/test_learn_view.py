"""``showlab learn view``: the episode as a recording, the scene's nodes, the export, the CLI,
and (browser) the view drawing the drones and the obstacles."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from control.learn.policies import apf_leader
from control.learn.trace import trace_episode
from planner.obstacles import obstacles_from_json
from server.viewer.learn_scene import (
    ALTITUDE_M,
    LEADER_RGB,
    SAMPLES_PER_STEP,
    export_learn_view,
    open_learn_view,
    trace_recording,
)
from tests.viewer.test_export import read_viser

SEED = 3


@pytest.fixture(scope="module")
def trace():
    return trace_episode(apf_leader, "large_sparse", SEED)


def test_the_recording_is_the_trace_at_the_flight_level_between_the_steps_interpolated(trace):
    rec = trace_recording(trace)
    steps = len(trace.t_s) - 1
    assert rec.n_drones == 5 and rec.n_samples == steps * SAMPLES_PER_STEP + 1
    np.testing.assert_allclose(rec.pos[::SAMPLES_PER_STEP, :, :2], trace.positions, atol=1e-3)
    assert np.all(rec.pos[..., 2] == ALTITUDE_M)
    half = rec.pos[SAMPLES_PER_STEP // 2 + 1]  # within the first step: on the straight segment
    w = rec.t[SAMPLES_PER_STEP // 2 + 1] / trace.dt_s
    np.testing.assert_allclose(half[:, :2], (1 - w) * trace.positions[0] + w * trace.positions[1],
                               atol=1e-3)
    obstacles = obstacles_from_json(rec.meta["obstacles"])
    assert [o.radius_m for o in obstacles] == pytest.approx(trace.radii.tolist())
    assert all(o.height_m > ALTITUDE_M for o in obstacles)
    assert rec.led[0, 0].tolist() == list(LEADER_RGB)


def test_the_scene_holds_drones_obstacles_path_goal_slots_forces_and_the_outcome(trace):
    view = open_learn_view(trace, "apf", forces=True, port=0)
    session, layer = view.session, view.layer
    try:
        scene = session.scene
        assert scene.core.points.shape == (5, 3) and scene.core.points.dtype == np.float32
        assert [n.name for n in scene.obstacles.nodes] == [
            f"/obstacles/{k}" for k in range(len(trace.radii))]
        assert scene.layers[-1] is layer
        assert layer.path.points.shape == (len(trace.t_s) - 1, 2, 3)
        assert layer.goal.points.shape[1:] == (2, 3)
        mid = len(trace.t_s) // 2
        session.seek(float(trace.t_s[mid]))
        session.render_now()
        np.testing.assert_allclose(layer.slots.points[:, :2], trace.slots[mid], atol=1e-3)
        np.testing.assert_allclose(layer.forces.points[:, 0, :2], trace.positions[mid],
                                   atol=1e-3)
        session.seek(float(trace.t_s[-1]))
        session.render_now()
        np.testing.assert_allclose(layer.slots.points[:, :2], trace.slots[-1], atol=1e-3)
        np.testing.assert_allclose(scene.core.points[0, :2], trace.leader[-1], atol=1e-3)
        episode = view.outcome.content
        assert "scenario **large_sparse**" in episode and f"seed {SEED}" in episode
        assert "success:" in episode and "formation error" in episode
    finally:
        session.close()


def test_the_export_moves_the_slots_with_the_leader_frame_by_frame(trace, tmp_path: Path):
    result = export_learn_view(trace, tmp_path / "out", forces=True)
    messages = read_viser(result.scene_file)["messages"]
    names = {m.get("name") for _, m in messages}
    assert {"/learn/path", "/learn/goal", "/learn/slots", "/learn/forces",
            "/obstacles/0"} <= names
    slot_updates = [m for _, m in messages if m["type"] == "SceneNodeUpdateMessage"
                    and m["name"] == "/learn/slots" and "points" in m["updates"]]
    assert len(slot_updates) == result.frames - 1  # the first frame's: those it starts with


def test_the_cli_exports_an_episode_and_refuses_a_missing_policy(tmp_path: Path, capsys):
    from server.cli import main

    assert main(["learn", "view", "--scenario", "small-dense", "--seed", "2",
                 "--export", str(tmp_path / "v")]) == 0
    assert (tmp_path / "v" / "index.html").is_file()
    assert "small_dense seed 2" in capsys.readouterr().out
    assert main(["learn", "view", "--policy", str(tmp_path / "none.zip")]) == 2
    assert "no policy file" in capsys.readouterr().err


def _gold(img: np.ndarray) -> np.ndarray:
    """Pixels of the leader's colour (LEADER_RGB, or its glow): red and green over blue."""
    r, g, b = (img[..., c].astype(int) for c in range(3))
    return (r > 150) & (g > 100) & (r - b > 90) & (g - b > 50)


@pytest.mark.browser
@pytest.mark.slow
def test_the_learn_view_draws_the_drones_and_the_obstacles_in_the_browser(browser_page, trace,
                                                                         tmp_path):
    from server.viewer import cameras
    from tests.docs_images import images_folder
    from tests.viewer.browser_helpers import (
        in_region,
        near,
        pause,
        project,
        screenshot,
        wait_for,
    )
    from tests.viewer.test_browser import (
        open_in_browser,
        wait_for_camera,
    )
    from tests.viewer.test_obstacles import _brown

    session = open_learn_view(trace, "apf", forces=True, port=0).session
    page = browser_page
    page.set_default_timeout(120_000)  # SwiftShader drawing the large field on a loaded machine
    try:
        mid = len(trace.t_s) // 2
        session.seek(float(trace.t_s[mid]))
        client = open_in_browser(page, session, "?logCamera")
        # the "software WebGL" notice is hidden rather than clicked away (a click on a loaded
        # machine can time out while SwiftShader draws the large field)
        page.add_style_tag(content=".mantine-Notifications-root { display: none !important; }")
        leader = np.array([[*trace.leader[mid], ALTITUDE_M]])
        look = np.array([*trace.leader[mid], ALTITUDE_M])
        k = int(np.argmin(np.linalg.norm(trace.centers - trace.leader[mid], axis=1)))
        between = (look + np.array([*trace.centers[k], ALTITUDE_M])) / 2.0
        away = between[:2] - np.array([*trace.centers[k]])
        side = np.array([-away[1], away[0]]) / max(np.linalg.norm(away), 1e-9)
        eye = between + np.array([*(side * 260.0), 190.0])
        pose = cameras.CameraPose(tuple(eye), tuple(between))
        session.set_camera(pose)
        wait_for_camera(page, pose.position, "the episode")
        uv = project(client.camera, leader)
        # SwiftShader on a loaded machine fades the first frames in: wait for the leader's gold
        wait_for(lambda: bool(near(in_region(_gold(screenshot(page))), uv, radius_px=8).all()),
                 timeout_s=90.0, page=page, what="the leader drone to be drawn")
        pause(page, 2.0)
        img = screenshot(page)
        out = images_folder() / "learn-view.png"
        Image.fromarray(img).save(out)
        assert near(in_region(_gold(img)), uv, radius_px=8).all(), f"no leader drone: {out}"
        c, r = trace.centers[k], trace.radii[k]
        wall = np.array([[c[0] + r * np.cos(a), c[1] + r * np.sin(a), z]
                         for a in np.linspace(0, 2 * np.pi, 12, endpoint=False)
                         for z in (5.0, 20.0, 35.0)])
        assert near(in_region(_brown(img)), project(client.camera, wall), radius_px=6).any(), \
            f"no obstacle: {out}"
    finally:
        session.close()
