"""The Plan: per drone a piecewise path through shared waypoint times, with LED keyframes.

Invariants (checked on construction, :meth:`Plan.validate`):

* ``times`` float64 (K,), strictly increasing seconds, K >= 1; waypoint ``k`` of every drone
  is reached at ``times[k]`` (the times are shared by all drones; a drone that does not move in
  a segment simply holds).
* ``positions`` float64 (N, K, 3) metres; segment ``k`` moves drone ``i`` on the straight line
  from ``positions[i, k]`` to ``positions[i, k + 1]`` with the time scaling ``scalings[k]``
  (see :mod:`planner.trajectories.timing`), starting and ending at rest.
* every move respects ``limits`` (horizontal, climb and descent speed, acceleration); a plan
  that does not raises ValueError naming the drone and segment.
* LED keyframes: ``led_times`` (L,) non-decreasing seconds, ``led_colors`` uint8 (L, N, 3),
  ``led_effects`` (L,) one entry per keyframe: an effect name for every drone, or a tuple of
  N names, one per drone (per-group effects); from ``led_times[l]`` until the next keyframe
  drone ``i`` shows ``led_colors[l, i]`` with its effect of keyframe ``l``
  (:meth:`Plan.effect_codes`). A per-drone entry naming one effect for all is stored as that
  name, so the JSON of a plan without per-group effects is what it always was.
* ``targets`` float64 (N, 3) or None: where each drone is meant to end (the final formation).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from planner.atomic import write_atomic
from planner.collision import pairwise_closest_approach
from planner.leds import EFFECT_CODE, EFFECTS, effect_phase, shown_colors
from planner.limits import DroneLimits
from planner.recording import DroneState, Recording
from planner.trajectories import timing

PLAN_FORMAT = "showlab-plan"
PLAN_VERSION = 1
DEFAULT_RATE_HZ = 25.0
#: Moves shorter than this (m) count as none (rounding in computed waypoints).
STILL_M = 1e-9
#: A drone at or below this height (m) counts as on the ground.
GROUND_Z_M = 0.05
WHITE = (255, 255, 255)
#: Period (s) of the blink, pulse and rainbow effects (client_api's set_led default).
LED_PERIOD_S = 1.0


@dataclass
class Plan:
    """A planned show; see the module docstring for shapes, units and invariants."""

    times: np.ndarray
    positions: np.ndarray
    scalings: tuple[str, ...] = ()
    led_times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    led_colors: np.ndarray | None = None
    led_effects: tuple[str | tuple[str, ...], ...] = ()
    targets: np.ndarray | None = None
    method: str = ""
    meta: dict[str, Any] = field(default_factory=dict)
    limits: DroneLimits = field(default_factory=DroneLimits)

    def __post_init__(self) -> None:
        self.times = np.asarray(self.times, dtype=np.float64).reshape(-1)
        self.positions = np.asarray(self.positions, dtype=np.float64)
        if self.positions.ndim == 2:  # a single waypoint: the plan holds still
            self.positions = self.positions[:, None, :]
        n_seg = max(self.times.shape[0] - 1, 0)
        self.scalings = tuple(self.scalings) if self.scalings else ("min_jerk",) * n_seg
        self.led_times = np.asarray(self.led_times, dtype=np.float64).reshape(-1)
        n = self.positions.shape[0]
        if self.led_colors is None:
            self.led_colors = np.zeros((0, n, 3), dtype=np.uint8)
        colors = np.asarray(self.led_colors)
        if colors.size and (colors.min() < 0 or colors.max() > 255):
            raise ValueError("LED colours must be in 0..255")
        self.led_colors = colors.astype(np.uint8).reshape(-1, n, 3)
        self.led_effects = (tuple(_effect_entry(e) for e in self.led_effects)
                            if self.led_effects else ("solid",) * self.led_times.shape[0])
        if self.targets is not None:
            self.targets = np.asarray(self.targets, dtype=np.float64)
        self.validate()

    # ------------------------------------------------------------------ shape
    @property
    def n_drones(self) -> int:
        return int(self.positions.shape[0])

    @property
    def n_waypoints(self) -> int:
        return int(self.times.shape[0])

    @property
    def durations_s(self) -> np.ndarray:
        """(K-1,) seconds each segment lasts."""
        return np.diff(self.times)

    @property
    def duration_s(self) -> float:
        return float(self.times[-1] - self.times[0])

    @property
    def starts(self) -> np.ndarray:
        """(N, 3) where each drone begins."""
        return self.positions[:, 0]

    @property
    def ends(self) -> np.ndarray:
        """(N, 3) where each drone finishes."""
        return self.positions[:, -1]

    def path_lengths_m(self) -> np.ndarray:
        """(N,) metres each drone flies."""
        return np.linalg.norm(np.diff(self.positions, axis=1), axis=2).sum(axis=1)

    def validate(self) -> None:
        """Raise ValueError naming the first field (or drone and segment) that breaks a rule."""
        k = self.times.shape[0]
        if k < 1:
            raise ValueError("a plan needs at least one waypoint time")
        if not np.all(np.isfinite(self.times)) or np.any(np.diff(self.times) <= 0):
            raise ValueError("plan waypoint times must be finite and strictly increasing")
        if self.positions.ndim != 3 or self.positions.shape[1:] != (k, 3):
            raise ValueError(f"positions must have shape (N, {k}, 3), got {self.positions.shape}")
        if not np.all(np.isfinite(self.positions)):
            raise ValueError("plan positions must be finite")
        if len(self.scalings) != k - 1:
            raise ValueError(f"need {k - 1} segment scalings, got {len(self.scalings)}")
        for name in self.scalings:
            timing.check_scaling(name)
        n_led = self.led_times.shape[0]
        if self.led_colors.shape[0] != n_led or len(self.led_effects) != n_led:
            raise ValueError("led_times, led_colors and led_effects must have one entry per "
                             f"keyframe ({n_led})")
        if np.any(np.diff(self.led_times) < 0):
            raise ValueError("LED keyframe times must be non-decreasing")
        n = self.n_drones
        for key, entry in enumerate(self.led_effects):
            if not isinstance(entry, str) and len(entry) != n:
                raise ValueError(f"LED keyframe {key} has {len(entry)} per-drone effects for "
                                 f"{n} drones")
            for effect in (entry,) if isinstance(entry, str) else entry:
                if effect not in EFFECTS:
                    raise ValueError(f"unknown LED effect {effect!r}; choose one of "
                                     f"{', '.join(EFFECTS)}")
        if self.targets is not None and self.targets.shape != (n, 3):
            raise ValueError(f"targets must have shape ({n}, 3), got {self.targets.shape}")
        self.check_limits()

    def check_limits(self) -> None:
        """Raise ValueError naming each drone and segment that is faster than ``limits``."""
        if self.n_waypoints < 2:
            return
        deltas = np.diff(self.positions, axis=1)
        problems: list[str] = []
        for name in set(self.scalings):
            cols = np.array([s == name for s in self.scalings])
            problems += timing.limit_violations(deltas[:, cols], self.durations_s[cols],
                                                self.limits, name, np.flatnonzero(cols))
        if problems:
            shown = "; ".join(problems[:5]) + ("; ..." if len(problems) > 5 else "")
            raise ValueError(f"plan is too fast for the drone limits ({len(problems)} moves): "
                             f"{shown}")

    # --------------------------------------------------------------- sampling
    def state_at(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Exact ``(pos, vel, acc)`` each (T, N, 3) at times ``t_s`` (T,), clamped to the plan."""
        t = np.clip(np.asarray(t_s, dtype=np.float64), self.times[0], self.times[-1])
        n = self.n_drones
        if self.n_waypoints == 1:
            pos = np.broadcast_to(self.positions[:, 0], (t.shape[0], n, 3)).copy()
            return pos, np.zeros_like(pos), np.zeros_like(pos)
        seg = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, self.n_waypoints - 2)
        dur = self.durations_s[seg]
        u = (t - self.times[seg]) / dur
        s, ds, dds = (np.empty_like(u) for _ in range(3))
        names = np.array(self.scalings)[seg]
        for name in set(self.scalings):
            m = names == name
            s[m], ds[m], dds[m] = timing.scale(name, u[m])
        p0 = self.positions[:, seg].transpose(1, 0, 2)  # (T, N, 3)
        delta = (self.positions[:, seg + 1] - self.positions[:, seg]).transpose(1, 0, 2)
        pos = p0 + s[:, None, None] * delta
        vel = (ds / dur)[:, None, None] * delta
        acc = (dds / dur**2)[:, None, None] * delta
        return pos, vel, acc

    def sample_times(self, rate_hz: float = DEFAULT_RATE_HZ) -> np.ndarray:
        """Sample times at ``rate_hz`` from the first waypoint, always including the last."""
        if rate_hz <= 0:
            raise ValueError(f"sample rate must be > 0 Hz, got {rate_hz}")
        t = self.times[0] + np.arange(0.0, self.duration_s, 1.0 / rate_hz)
        if t.shape[0] == 0 or self.times[-1] - t[-1] > 1e-9:
            t = np.append(t, self.times[-1])
        return t

    def leds_at(self, t_s: np.ndarray) -> np.ndarray:
        """(T, N, 3) uint8 colour shown at each time (white when there are no keyframes).

        Effects run from their keyframe with a period of :data:`LED_PERIOD_S`, as the
        simulator shows them: ``blink`` on for the first half of each period, ``pulse`` scaled
        by ``0.5 + 0.5 cos(2 pi phase)``, ``rainbow`` cycling the hue at the colour's
        brightness.
        """
        t = np.asarray(t_s, dtype=np.float64)
        if self.led_times.shape[0] == 0:
            return np.full((t.shape[0], self.n_drones, 3), WHITE, dtype=np.uint8)
        key = np.clip(np.searchsorted(self.led_times, t, side="right") - 1, 0, None)
        phase = effect_phase(t - self.led_times[key], LED_PERIOD_S)
        return shown_colors(self.led_colors[key], self.effect_codes()[key], phase[:, None])

    def effect_codes(self) -> np.ndarray:
        """(L, N) uint8 effect code (:data:`planner.leds.EFFECTS` index) of each drone at each
        LED keyframe."""
        codes = np.zeros((len(self.led_effects), self.n_drones), dtype=np.uint8)
        for key, entry in enumerate(self.led_effects):
            codes[key] = EFFECT_CODE[entry] if isinstance(entry, str) else \
                [EFFECT_CODE[e] for e in entry]
        return codes

    def states_at(self, t_s: np.ndarray, pos: np.ndarray) -> np.ndarray:
        """(T, N) DroneState: LANDED on the ground, TAKING_OFF / LANDING in segments that leave
        / reach the ground, FLYING otherwise."""
        t = np.clip(np.asarray(t_s, dtype=np.float64), self.times[0], self.times[-1])
        on_ground = self.positions[:, :, 2] <= GROUND_Z_M  # (N, K)
        state = np.full(pos.shape[:2], DroneState.FLYING, dtype=np.uint8)
        if self.n_waypoints > 1:
            seg = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0,
                          self.n_waypoints - 2)
            leaves, reaches = on_ground[:, seg].T, on_ground[:, seg + 1].T  # (T, N)
            state[leaves & ~reaches] = DroneState.TAKING_OFF
            state[reaches & ~leaves] = DroneState.LANDING
        state[pos[:, :, 2] <= GROUND_Z_M] = DroneState.LANDED
        return state

    def sample(self, rate_hz: float = DEFAULT_RATE_HZ) -> Recording:
        """The plan as a Recording at ``rate_hz``: exact positions and velocities of the path."""
        t = self.sample_times(rate_hz)
        pos, vel, _ = self.state_at(t)
        targets = self.targets if self.targets is not None else self.ends
        meta = {"source": "plan", "method": self.method, "sample_rate_hz": float(rate_hz),
                "plan_meta": self.meta}
        return Recording(t=t, pos=pos, vel=vel, led=self.leds_at(t),
                         state=self.states_at(t, pos), meta=meta, targets=targets)

    def to_recording(self) -> Recording:
        """:meth:`sample` at the default 25 Hz (what exports and the viewer call)."""
        return self.sample(DEFAULT_RATE_HZ)

    # ------------------------------------------------------------ composition
    def with_leds(self, times: np.ndarray, colors: np.ndarray,
                  effects: tuple[str | tuple[str, ...], ...] = ()) -> Plan:
        """A copy with these LED keyframes instead of the current ones (``effects``: as
        :attr:`led_effects`)."""
        return replace(self, led_times=times, led_colors=colors, led_effects=effects)

    def permuted(self, order: np.ndarray) -> Plan:
        """The same show with drone ``i`` of the result flying drone ``order[i]``'s path."""
        order = np.asarray(order, dtype=np.int64)
        return replace(self, positions=self.positions[order],
                       led_colors=self.led_colors[:, order],
                       led_effects=tuple(e if isinstance(e, str) else tuple(e[i] for i in order)
                                         for e in self.led_effects),
                       targets=None if self.targets is None else self.targets[order])

    # -------------------------------------------------------------------- I/O
    def to_json_dict(self) -> dict[str, Any]:
        return {
            "format": PLAN_FORMAT, "version": PLAN_VERSION,
            "method": self.method,
            "times": self.times.tolist(),
            "positions": self.positions.tolist(),
            "scalings": list(self.scalings),
            "leds": {"times": self.led_times.tolist(), "colors": self.led_colors.tolist(),
                     "effects": [e if isinstance(e, str) else list(e)
                                 for e in self.led_effects]},
            "targets": None if self.targets is None else self.targets.tolist(),
            "limits": self.limits.model_dump(),
            "meta": self.meta,
        }

    @classmethod
    def from_json_dict(cls, d: dict[str, Any]) -> Plan:
        if d.get("format") != PLAN_FORMAT or d.get("version") != PLAN_VERSION:
            raise ValueError(f"not a Showlab plan (format {PLAN_FORMAT!r} version "
                             f"{PLAN_VERSION}): got {d.get('format')!r} {d.get('version')!r}")
        n = len(d["positions"])
        leds = d.get("leds", {})
        return cls(times=d["times"], positions=d["positions"], scalings=tuple(d["scalings"]),
                   led_times=leds.get("times", []),
                   led_colors=np.asarray(leds.get("colors", []), dtype=np.int64).reshape(-1, n, 3),
                   led_effects=tuple(leds.get("effects", [])), targets=d.get("targets"),
                   method=d.get("method", ""), meta=d.get("meta", {}),
                   limits=DroneLimits(**d.get("limits", {})))

    def save(self, path: str | Path) -> Path:
        """Write the plan as JSON (atomically: never a half-written file)."""
        text = json.dumps(self.to_json_dict())
        return write_atomic(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))

    @classmethod
    def load(cls, path: str | Path) -> Plan:
        """Read a plan written by :meth:`save`; ValueError if the file is not one."""
        path = Path(path)
        try:
            return cls.from_json_dict(json.loads(path.read_text()))
        except (OSError, json.JSONDecodeError, KeyError, TypeError) as exc:
            raise ValueError(f"{path} is not a Showlab plan (.json): {exc}") from exc


def _effect_entry(entry: str | list | tuple) -> str | tuple[str, ...]:
    """A keyframe's effects as stored: a name, or a tuple of per-drone names unless they are
    all one name (then that name)."""
    if isinstance(entry, str):
        return entry
    names = tuple(entry)
    return names[0] if names and all(e == names[0] for e in names) else names


def closest_approach(plan: Plan) -> tuple[float, tuple[int, int]]:
    """The exact closest approach of any pair over ``plan`` (metres) and that pair.

    Exact because every segment shares one scaling (relative motion is a straight line).
    ``(inf, (-1, -1))`` for a single drone.
    """
    if plan.n_drones < 2 or plan.n_waypoints < 2:
        return float("inf"), (-1, -1)
    t = np.arange(plan.n_waypoints, dtype=np.float64)
    found = pairwise_closest_approach(t, plan.positions.transpose(1, 0, 2), 1e-3)
    return float(found.min_separation_m), tuple(int(k) for k in found.min_pair)


def from_moves(positions: np.ndarray, limits: DroneLimits, *, scaling: str = "min_jerk",
               t0_s: float = 0.0, **fields: Any) -> Plan:
    """A plan through ``positions`` (N, K, 3) with each segment as short as ``limits`` allow.

    Every segment lasts the shortest time that keeps every drone within the limits; a segment
    in which nobody moves more than :data:`STILL_M` is dropped.
    """
    positions = np.asarray(positions, dtype=np.float64)
    deltas = np.diff(positions, axis=1)
    still = np.abs(deltas).max(axis=(0, 2), initial=0.0) < STILL_M
    durations = timing.min_duration(deltas, limits, scaling).max(axis=0, initial=0.0)
    durations = np.where(still, 0.0, durations)
    keep = np.concatenate([[True], durations > 0])
    positions, durations = positions[:, keep], durations[keep[1:]]
    times = t0_s + np.concatenate([[0.0], np.cumsum(durations)])
    return Plan(times=times, positions=positions, scalings=(scaling,) * durations.shape[0],
                limits=limits, **fields)


def concatenate(plans: list[Plan], tol_m: float = 1e-6) -> Plan:
    """Fly ``plans`` one after another; each must begin where the one before ends."""
    if not plans:
        raise ValueError("nothing to concatenate")
    first = plans[0]
    times, positions, scalings = [first.times], [first.positions], list(first.scalings)
    led_t, led_c, led_e = [first.led_times], [first.led_colors], list(first.led_effects)
    end_t, end_pos = first.times[-1], first.ends
    for k, plan in enumerate(plans[1:], start=1):
        if plan.n_drones != first.n_drones:
            raise ValueError(f"plan {k} has {plan.n_drones} drones, plan 0 has {first.n_drones}")
        gap = np.abs(plan.starts - end_pos).max()
        if gap > tol_m:
            raise ValueError(f"plan {k} does not begin where plan {k - 1} ends "
                             f"(a drone is {gap:.3f} m away)")
        shift = end_t - plan.times[0]
        times.append(plan.times[1:] + shift)
        positions.append(plan.positions[:, 1:])
        scalings += plan.scalings
        led_t.append(plan.led_times + shift)
        led_c.append(plan.led_colors)
        led_e += plan.led_effects
        end_t, end_pos = plan.times[-1] + shift, plan.ends
    last = plans[-1]
    return Plan(times=np.concatenate(times), positions=np.concatenate(positions, axis=1),
                scalings=tuple(scalings), led_times=np.concatenate(led_t),
                led_colors=np.concatenate(led_c), led_effects=tuple(led_e),
                targets=last.targets, method="+".join(dict.fromkeys(p.method for p in plans)),
                meta={"parts": [p.meta for p in plans]}, limits=first.limits)
