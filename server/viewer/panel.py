"""The viser GUI panel: the show's figures, the minimum-separation plot, a legend, timeline and
camera controls, hotspot stepping and the drone inspector.

The panel only draws widgets and forwards what the user does to a :class:`PanelActions`
(the viewer session); it holds no show state of its own.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np
import viser
import viser.uplot

from planner.limits import ScoringParams
from server.viewer.scene_state import SEVERITY_LABELS, SEVERITY_RGB

#: Playback speeds offered, label -> factor.
SPEEDS = {"0.25×": 0.25, "0.5×": 0.5, "1×": 1.0, "2×": 2.0, "4×": 4.0, "8×": 8.0}
CAMERA_PRESETS = ("Show", "Overhead", "Audience", "Orbit", "Free")
#: Most points the minimum-separation plot sends to the browser.
PLOT_POINTS = 600


class PanelActions(Protocol):
    """What the panel asks the viewer session to do."""

    def toggle_play(self) -> None: ...
    def set_speed(self, factor: float) -> None: ...
    def seek(self, t_s: float) -> None: ...
    def step_frames(self, n: int) -> None: ...
    def camera_preset(self, name: str) -> None: ...
    def follow_drone(self, drone: int) -> None: ...
    def step_hotspot(self, direction: int) -> None: ...
    def select_drone(self, drone: int | None) -> None: ...
    def set_trails(self, enabled: bool) -> None: ...
    def set_layer_visible(self, layer: str, visible: bool) -> None: ...


def from_browser(action: Callable[[], object]) -> Callable[[viser.GuiEvent], None]:
    """An on_update callback running ``action`` only for changes a browser made (viser also
    calls callbacks when the server itself assigns a value, e.g. the playback moving the time
    slider; those must not seek)."""
    def callback(event: viser.GuiEvent) -> None:
        if event.client is not None:
            action()
    return callback


def downsample_min(t: np.ndarray, y: np.ndarray, max_points: int) -> tuple[np.ndarray, np.ndarray]:
    """At most ``max_points`` samples of (t, y) keeping each block's minimum (dips stay visible)."""
    if t.size <= max_points:
        return t, y
    starts = np.linspace(0, t.size, max_points, endpoint=False).astype(np.int64)
    return t[starts], np.minimum.reduceat(y, starts)


def legend_html(params: ScoringParams, grid_cell_m: float) -> str:
    """The legend: proximity line colours with their thresholds, markers, grid scale."""
    limits = (f"&lt; {params.warning_distance_m:g} m", f"&lt; {params.d_safe_m:g} m",
              f"&le; {2 * params.drone_radius_m:g} m")
    rows = "".join(
        f'<div><span style="display:inline-block;width:1.6em;height:0.35em;'
        f'background:rgb({r},{g},{b});margin-right:0.5em;vertical-align:middle"></span>'
        f"{label} ({limit})</div>"
        for (r, g, b), label, limit in zip(SEVERITY_RGB.tolist(), SEVERITY_LABELS, limits,
                                            strict=True))
    return (f'<div style="font-size:0.85em;line-height:1.6">{rows}'
            "<div>◆ white: report hotspot (a pair's closest approach below the warning "
            "distance; next ▶ visits them most severe first)</div>"
            "<div>● glowing disc: a lit drone, in its LED colour (white included)</div>"
            "<div>✱ grey cross, no glow: a crashed drone</div>"
            "<div>● faint blue: target formation</div>"
            f"<div>ground grid: {grid_cell_m:g} m cells</div></div>")


class ViewerPanel:
    """The GUI widgets of one viewer server. Timeline widgets start disabled (live mode) until
    :meth:`enable_timeline`."""

    def __init__(self, server: viser.ViserServer, actions: PanelActions, params: ScoringParams,
                 n_drones: int, grid_cell_m: float) -> None:
        gui = server.gui
        self._params = params
        self._plot_t: np.ndarray | None = None  # the curve set_timeline stored (downsampled)
        self._plot_y: np.ndarray | None = None
        self._plot_top = 1.0
        self._marked_at: float | None = None
        gui.configure_theme(dark_mode=True, control_width="medium", show_share_button=False)
        with gui.add_folder("Show"):
            self.figures = gui.add_markdown("")
            self.plot = gui.add_uplot(
                data=(np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2)),
                series=(
                    viser.uplot.Series(label="t (s)"),
                    viser.uplot.Series(label="min separation (m)", stroke="#7fd4ff", width=2,
                                       spanGaps=True),
                    viser.uplot.Series(label="d_safe", stroke="#ff3018", dash=(4, 4),
                                       spanGaps=True),
                    viser.uplot.Series(label="warning", stroke="#ffbe00", dash=(4, 4),
                                       spanGaps=True),
                    viser.uplot.Series(label="now", stroke="#ffffff", width=2),
                ),
                scales={"x": viser.uplot.Scale(time=False, auto=False, range=(0.0, 1.0)),
                        "y": viser.uplot.Scale(auto=False, range=(0.0, 1.0))},
                title="Minimum separation", aspect=1.6)
            self.legend = gui.add_html(legend_html(params, grid_cell_m))
        with gui.add_folder("Timeline"):
            self.play = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE, disabled=True)
            self.speed = gui.add_dropdown("Speed", tuple(SPEEDS), initial_value="1×",
                                          disabled=True)
            self.time = gui.add_slider("Time (s)", min=0.0, max=1.0, step=0.04,
                                       initial_value=0.0, disabled=True)
            self.step = gui.add_button_group("Step frame", ("◀ frame", "frame ▶"),
                                             visible=False)
        with gui.add_folder("Camera"):
            self.camera = gui.add_button_group("Preset", CAMERA_PRESETS)
            self.follow_id = gui.add_number("Follow drone", 0, min=0, max=n_drones - 1, step=1)
            self.follow = gui.add_button("Follow")
        with gui.add_folder("Hotspots"):
            self.hotspot_text = gui.add_markdown("No report yet.")
            self.hotspot_step = gui.add_button_group("Jump", ("◀ previous", "next ▶"),
                                                     visible=False)
        with gui.add_folder("Drone"):
            self.drone_id = gui.add_number("Drone id", 0, min=0, max=n_drones - 1, step=1)
            self.drone_text = gui.add_markdown("Click a drone, or choose its id.")
        with gui.add_folder("Display", expand_by_default=False):
            self.trails = gui.add_checkbox("Trails", False)
            self.layers = {name: gui.add_checkbox(label, True) for name, label in (
                ("halo", "Glow"), ("targets", "Target formation"),
                ("geofence", "Geofence"), ("proximity", "Proximity lines"))}
        self._wire(actions)

    def _wire(self, actions: PanelActions) -> None:
        self.play.on_click(lambda _: actions.toggle_play())
        self.speed.on_update(from_browser(lambda: actions.set_speed(SPEEDS[self.speed.value])))
        self.time.on_update(from_browser(lambda: actions.seek(float(self.time.value))))
        self.step.on_click(lambda e: actions.step_frames(-1 if e.target.value == "◀ frame" else 1))
        self.camera.on_click(lambda e: actions.camera_preset(e.target.value))
        self.follow.on_click(lambda _: actions.follow_drone(int(self.follow_id.value)))
        self.hotspot_step.on_click(
            lambda e: actions.step_hotspot(-1 if e.target.value == "◀ previous" else 1))
        self.drone_id.on_update(from_browser(
            lambda: actions.select_drone(int(self.drone_id.value))))
        self.trails.on_update(lambda _: actions.set_trails(bool(self.trails.value)))
        for name, box in self.layers.items():
            box.on_update(lambda _, name=name, box=box: actions.set_layer_visible(
                name, bool(box.value)))

    # ----------------------------------------------------------------- updates
    def enable_timeline(self, t0_s: float, t1_s: float, frame_s: float) -> None:
        """Turn the timeline controls on for a recording spanning [t0_s, t1_s]."""
        self.time.min, self.time.max = float(t0_s), float(max(t1_s, t0_s + frame_s))
        self.time.step = float(frame_s)
        for widget in (self.play, self.speed, self.time):
            widget.disabled = False
        self.step.visible = True

    def show_time(self, t_s: float, playing: bool) -> None:
        self.time.value = float(min(max(t_s, self.time.min), self.time.max))
        label = "Pause" if playing else "Play"
        if self.play.label != label:
            self.play.label = label
            self.play.icon = viser.Icon.PLAYER_PAUSE if playing else viser.Icon.PLAYER_PLAY

    def show_figures(self, lines: list[tuple[str, str]]) -> None:
        """The figures block: (name, value) rows."""
        text = "  \n".join(f"**{name}:** {value}" for name, value in lines)
        if self.figures.content != text:
            self.figures.content = text

    def set_timeline(self, t_s: np.ndarray, min_sep_m: np.ndarray) -> None:
        """Store the minimum-separation curve; :meth:`mark_now` draws it with the time marker."""
        self._marked_at = None
        self._plot_t = self._plot_y = None
        if len(t_s) == 0:
            return
        finite = np.where(np.isfinite(min_sep_m), min_sep_m, np.nan)
        self._plot_t, self._plot_y = downsample_min(np.asarray(t_s, np.float64), finite,
                                                    PLOT_POINTS)
        top = float(np.nanmax(np.append(self._plot_y, self._params.warning_distance_m))) * 1.1
        self._plot_top = top
        # Fixed ranges: the gaps (NaN) that draw the time marker must not enter auto-ranging.
        t0, t1 = float(self._plot_t[0]), float(max(self._plot_t[-1], self._plot_t[0] + 1e-3))
        self.plot.scales = {"x": viser.uplot.Scale(time=False, auto=False, range=(t0, t1)),
                            "y": viser.uplot.Scale(auto=False, range=(0.0, top))}

    def mark_now(self, t_s: float) -> None:
        """Redraw the plot with a vertical line at ``t_s`` (two samples inserted at that time)."""
        if self._plot_t is None or self._plot_y is None or self._marked_at == t_s:
            return  # nothing to plot, or already marked there (don't resend the same data)
        self._marked_at = t_s
        k = int(np.searchsorted(self._plot_t, t_s))
        nan2 = np.full(2, np.nan)
        x = np.concatenate([self._plot_t[:k], [t_s, t_s], self._plot_t[k:]])
        y = np.concatenate([self._plot_y[:k], nan2, self._plot_y[k:]])
        n = x.size
        now = np.full(n, np.nan)
        now[k], now[k + 1] = 0.0, self._plot_top
        self.plot.data = (x, y, np.full(n, self._params.d_safe_m),
                          np.full(n, self._params.warning_distance_m), now)

    def show_hotspots(self, text: str, count: int) -> None:
        self.hotspot_text.content = text
        self.hotspot_step.visible = count > 0

    def show_drone(self, drone: int | None, text: str) -> None:
        if drone is not None and int(self.drone_id.value) != drone:
            self.drone_id.value = drone
        if self.drone_text.content != text:
            self.drone_text.content = text
