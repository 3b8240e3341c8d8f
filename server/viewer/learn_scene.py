"""The learning lab's episode in the 3D view: ``showlab learn view`` (live) and its export.

An :class:`~control.learn.trace.EpisodeTrace` (planar, metres) becomes a
:class:`~planner.recording.Recording` flown at :data:`ALTITUDE_M` (:func:`trace_recording`),
so the viewer plays it as any show: one batched node for the five drones (float32), the paced
loop, the playback panel, the obstacles (vertical cylinders, :mod:`server.viewer.obstacles`).
The vehicle models move in a straight line within a step (x' = x + v' dt), so the trace is
sampled at :data:`SAMPLES_PER_STEP` per step by linear interpolation without inventing motion.

On top, one :class:`LearnLayer` (a :class:`~server.viewer.scene.TimedLayer`) adds:

* ``/learn/path`` the leader's whole path, one line-segments node (gold);
* ``/learn/goal`` the goal circle (``goal_radius_m``) on the flight level, green;
* ``/learn/slots`` the followers' desired slots x_L + r'_i, one point cloud that moves with the
  leader (hollow-looking cyan diamonds);
* ``/learn/forces`` (optional) the APF repulsion on each drone as an arrow from the drone, one
  line-segments node, length :data:`ARROW_M` · tanh(‖F‖ / :data:`FORCE_REF_MPS2`) (the force
  near an obstacle spans many decades; the arrow's direction is exact, its length saturates).

The panel gains an "Episode" folder (first) with the outcome ``fly`` scored: success,
collision-free, completion time, mean formation error, least obstacle clearance.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import viser

from control.learn.trace import EpisodeTrace
from planner.limits import ScoringParams
from planner.obstacles import Cylinder
from planner.recording import DroneState, Recording
from server.viewer.export import ExportResult, export_show
from server.viewer.playback import open_playback
from server.viewer.scene import ShowScene
from server.viewer.scene_state import frame_index
from server.viewer.servers import DEFAULT_HOST, DEFAULT_PORT
from server.viewer.session import ViewerSession

#: The flight level of the planar episode, metres; obstacles stand twice as tall.
ALTITUDE_M = 20.0
SAMPLES_PER_STEP = 5
LEADER_RGB = (255, 200, 40)
FOLLOWER_RGB = (120, 220, 255)
PATH_RGB = (230, 170, 40)
GOAL_RGB = (80, 230, 120)
SLOT_RGB = (90, 200, 255)
FORCE_RGB = (255, 90, 200)
ARROW_M = 25.0
FORCE_REF_MPS2 = 1.0
_CIRCLE_SEGMENTS = 48


def sample_times(trace: EpisodeTrace) -> np.ndarray:
    """The recording's sample times (S,) s: :data:`SAMPLES_PER_STEP` per step, both ends."""
    return np.linspace(0.0, trace.t_s[-1], (len(trace.t_s) - 1) * SAMPLES_PER_STEP + 1)


def _interp(t: np.ndarray, t_s: np.ndarray, values: np.ndarray) -> np.ndarray:
    """``values`` (T, ...) at the increasing times ``t_s`` linearly interpolated to ``t`` (S,)
    within [t_s[0], t_s[-1]], all columns at once."""
    if len(t_s) < 2:
        return np.repeat(values[:1], len(t), axis=0)
    k = np.clip(np.searchsorted(t_s, t, side="right") - 1, 0, len(t_s) - 2)
    w = ((t - t_s[k]) / (t_s[k + 1] - t_s[k])).reshape(-1, *([1] * (values.ndim - 1)))
    return (1.0 - w) * values[k] + w * values[k + 1]


def _lift(xy: np.ndarray) -> np.ndarray:
    """Planar points (..., 2) at the flight level (..., 3)."""
    return np.concatenate([xy, np.full((*xy.shape[:-1], 1), ALTITUDE_M)], axis=-1)


def trace_recording(trace: EpisodeTrace) -> Recording:
    """The episode as a recording (see the module docstring): leader drone 0, followers 1..n,
    all flying, the obstacles and a geofence round the field in ``meta``."""
    t = sample_times(trace)
    pos = _lift(_interp(t, trace.t_s, trace.positions))
    vel = np.gradient(pos, t, axis=0) if len(t) > 1 else np.zeros_like(pos)
    n = pos.shape[1]
    led = np.broadcast_to(np.array([LEADER_RGB] + [FOLLOWER_RGB] * (n - 1), np.uint8),
                          (len(t), n, 3))
    obstacles = [Cylinder(name=f"obstacle {k}", centre_m=(float(c[0]), float(c[1])),
                          radius_m=float(r), height_m=2.0 * ALTITUDE_M)
                 for k, (c, r) in enumerate(zip(trace.centers, trace.radii, strict=True))]
    xy = np.concatenate([trace.positions.reshape(-1, 2), trace.goal[None],
                         (trace.centers - trace.radii[:, None]).reshape(-1, 2),
                         (trace.centers + trace.radii[:, None]).reshape(-1, 2)])
    lo, hi = xy.min(axis=0) - 20.0, xy.max(axis=0) + 20.0
    meta = {"source": f"showlab learn view ({trace.scenario}, seed {trace.seed})",
            "obstacles": [o.model_dump(mode="json") for o in obstacles],
            "geofence": {"min_xyz": (float(lo[0]), float(lo[1]), 0.0),
                         "max_xyz": (float(hi[0]), float(hi[1]), 3.0 * ALTITUDE_M)}}
    return Recording(t=t, pos=pos, vel=vel, led=led,
                     state=np.full((len(t), n), DroneState.FLYING, np.uint8), meta=meta)


def force_arrows(origins: np.ndarray, forces: np.ndarray) -> np.ndarray:
    """Arrows (N, 2, 3) float32 from ``origins`` (N, 3) along planar ``forces`` (N, 2) m/s²,
    :data:`ARROW_M` · tanh(‖F‖ / :data:`FORCE_REF_MPS2`) long (zero force: a point)."""
    norm = np.linalg.norm(forces, axis=-1, keepdims=True)
    step = forces / np.maximum(norm, 1e-12) * ARROW_M * np.tanh(norm / FORCE_REF_MPS2)
    tips = origins + np.concatenate([step, np.zeros((len(step), 1))], axis=-1)
    return np.stack([origins, tips], axis=1).astype(np.float32)


def goal_circle(goal: np.ndarray, radius_m: float) -> np.ndarray:
    """The goal's circle (segments, 2, 3) float32 on the flight level."""
    a = 2.0 * np.pi * np.arange(_CIRCLE_SEGMENTS + 1) / _CIRCLE_SEGMENTS
    ring = _lift(goal + radius_m * np.stack([np.cos(a), np.sin(a)], axis=-1))
    return np.stack([ring[:-1], ring[1:]], axis=1).astype(np.float32)


class LearnLayer:
    """The episode's overlay nodes on one scene; :meth:`show_at` moves the slots and arrows."""

    def __init__(self, scene: ShowScene, trace: EpisodeTrace, forces: bool = False) -> None:
        api = scene.server.scene
        self.trace = trace
        self._t = sample_times(trace)
        self._slots = _lift(_interp(self._t, trace.t_s, trace.slots)).astype(np.float32)
        self._pos = _lift(_interp(self._t, trace.t_s, trace.positions))
        path = _lift(trace.leader)
        self.path = api.add_line_segments(
            "/learn/path", np.stack([path[:-1], path[1:]], axis=1).astype(np.float32),
            np.array(PATH_RGB, np.uint8), thickness=2.0, thickness_units="screen")
        self.goal = api.add_line_segments(
            "/learn/goal", goal_circle(trace.goal, trace.goal_radius_m),
            np.array(GOAL_RGB, np.uint8), thickness=3.0, thickness_units="screen")
        self.slots = api.add_point_cloud(
            "/learn/slots", self._slots[0], np.array(SLOT_RGB, np.uint8),
            point_size=1.5 * scene.style.drone_size_m, point_shape="diamond",
            point_shading="flat", precision="float32")
        self._shown = 0  # the sample shown: the nodes start at the first
        self.forces = None
        if forces:
            self.forces = api.add_line_segments(
                "/learn/forces", self._arrows(0), np.array(FORCE_RGB, np.uint8),
                thickness=2.0, thickness_units="screen")

    def _arrows(self, k: int) -> np.ndarray:
        step = min(k // SAMPLES_PER_STEP, len(self.trace.t_s) - 1)  # held over the step
        return force_arrows(self._pos[k], self.trace.repulsion[step])

    def show_at(self, t_s: float) -> None:
        k = frame_index(self._t, t_s)
        if k == self._shown:
            return
        self._shown = k
        self.slots.points = self._slots[k]
        if self.forces is not None:
            self.forces.points = self._arrows(k)


def outcome_markdown(trace: EpisodeTrace, policy_name: str, forces: bool = False) -> str:
    """The episode's outcome as the panel shows it (Markdown)."""
    o = trace.outcome
    done = f"{float(o.time_s[0]):.1f} s" if bool(o.success[0]) else "— (goal not reached)"
    return "\n".join([
        f"**{policy_name}** leader, scenario **{trace.scenario}**, seed {trace.seed}",
        "",
        f"- success: **{'yes' if bool(o.success[0]) else 'no'}**",
        f"- collision-free: **{'yes' if bool(o.collision_free[0]) else 'no'}**",
        f"- completion: {done}",
        f"- formation error (mean): {float(o.formation_error_m[0]):.1f} m",
        f"- least obstacle clearance: {float(o.min_obstacle_clearance_m[0]):.1f} m",
        "",
        "gold: the leader and its path · cyan: followers · ◆ their desired slots · "
        "green ring: the goal" + (" · magenta: APF repulsion" if forces else "")])


@dataclass(frozen=True)
class LearnView:
    """A served episode: the viewer session (``close()`` it), its overlay, the outcome text."""

    session: ViewerSession
    layer: LearnLayer
    outcome: viser.GuiMarkdownHandle


def open_learn_view(trace: EpisodeTrace, policy_name: str, *, forces: bool = False,
                    host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
                    server: viser.ViserServer | None = None) -> LearnView:
    """Serve the episode (see the module docstring)."""
    session = open_playback(trace_recording(trace), ScoringParams(), host=host, port=port,
                            server=server)
    with session.server.gui.add_folder("Episode", order=-1.0):
        outcome = session.server.gui.add_markdown(outcome_markdown(trace, policy_name, forces))
    layer = LearnLayer(session.scene, trace, forces)
    session.add_layer(layer)
    return LearnView(session, layer, outcome)


def export_learn_view(trace: EpisodeTrace, out_dir: str | Path, *, forces: bool = False
                      ) -> ExportResult:
    """The episode as a static replay in ``out_dir`` (as ``showlab view --export`` writes)."""
    return export_show(trace_recording(trace), out_dir,
                       decorate=lambda scene: scene.add_layer(LearnLayer(scene, trace, forces)))
