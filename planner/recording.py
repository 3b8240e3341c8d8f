"""The Recording: what a simulation (or a sampled plan) produces and everything downstream reads.

A Recording is columnar: one row per sample time, one column per drone.

Invariants (checked by :meth:`Recording.validate`, called on construction and on load):

* ``t`` is float64 seconds, shape (T,), strictly increasing, T >= 1.
* ``pos`` and ``vel`` are float32, shape (T, N, 3), metres and metres per second
  (x east, y north, z up).
* ``led`` is uint8, shape (T, N, 3): the RGB colour each drone *actually showed* at that sample
  (blink, pulse and rainbow effects already applied).
* ``state`` is uint8, shape (T, N): a :class:`DroneState` per drone per sample.
* ``events`` is a list of :class:`Event` in time order.
* ``link`` maps a statistic name to a per-drone array of shape (N,)
  (see :data:`LINK_STATS`); empty for plans, which have no radio link.
* ``targets`` is float64 (N, 3) metres or None: where each drone was meant to end.
* ``meta`` is a JSON-serialisable dict (assignment id, seed, simulator and link settings,
  software version, sample rate ...).

Between two samples a drone is taken to move in a straight line at constant velocity;
scoring relies on that reading (closest approach is computed continuously on it).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from enum import IntEnum
from pathlib import Path
from typing import Any

import numpy as np

from planner.atomic import write_atomic

FORMAT_VERSION = 1

#: Per-drone link statistics a simulated recording carries in ``Recording.link``.
LINK_STATS = (
    "sent",  # packets the ground station sent to the drone (first tries and resends)
    "delivered",  # commands that reached the drone
    "lost",  # packets lost (either direction)
    "resent",  # resends after a loss
    "failed",  # commands given up after the retry limit
    "latency_mean_s",  # mean time from a command's submission to its delivery, seconds
)


class DroneState(IntEnum):
    """What a drone is doing; stored as uint8 in ``Recording.state``."""

    LANDED = 0
    TAKING_OFF = 1
    FLYING = 2
    LANDING = 3
    CRASHED = 4
    FAILSAFE = 5


class EventKind:
    """The event kinds a recording may hold (plain strings, so JSON stays readable)."""

    COMMAND_SENT = "command_sent"
    COMMAND_DELIVERED = "command_delivered"
    COMMAND_LOST = "command_lost"
    COMMAND_FAILED = "command_failed"
    COLLISION = "collision"
    OBSTACLE_COLLISION = "obstacle_collision"  # a drone touched an obstacle (data: which)
    CRASH = "crash"
    GROUND_IMPACT = "ground_impact"
    LINK_LOSS = "link_loss"
    FAILSAFE = "failsafe"
    GEOFENCE_BREACH = "geofence_breach"
    SCRIPT_ERROR = "script_error"
    TIME_LIMIT = "time_limit"
    AUTO_LAND = "auto_land"  # the show landed these drones after its script stopped early


@dataclass(frozen=True)
class Event:
    """One typed record: what happened, when (seconds of show time) and to which drones."""

    kind: str
    t_s: float
    drones: tuple[int, ...] = ()
    data: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "t_s": self.t_s, "drones": list(self.drones), "data": self.data}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Event:
        return cls(str(d["kind"]), float(d["t_s"]), tuple(int(i) for i in d.get("drones", ())),
                   dict(d.get("data", {})))


@dataclass
class Recording:
    """Sampled states of a show. See the module docstring for shapes, units and invariants."""

    t: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    led: np.ndarray
    state: np.ndarray
    events: list[Event] = field(default_factory=list)
    meta: dict[str, Any] = field(default_factory=dict)
    link: dict[str, np.ndarray] = field(default_factory=dict)
    targets: np.ndarray | None = None

    def __post_init__(self) -> None:
        self.t = np.asarray(self.t, dtype=np.float64)
        self.pos = np.asarray(self.pos, dtype=np.float32)
        self.vel = np.asarray(self.vel, dtype=np.float32)
        self.led = np.asarray(self.led, dtype=np.uint8)
        self.state = np.asarray(self.state, dtype=np.uint8)
        self.link = {k: np.asarray(v) for k, v in self.link.items()}
        if self.targets is not None:
            self.targets = np.asarray(self.targets, dtype=np.float64)
        self.validate()

    # ------------------------------------------------------------------ shape
    @property
    def n_drones(self) -> int:
        return int(self.pos.shape[1])

    @property
    def n_samples(self) -> int:
        return int(self.t.shape[0])

    @property
    def duration_s(self) -> float:
        return float(self.t[-1] - self.t[0])

    @property
    def sample_rate_hz(self) -> float:
        """Nominal sample rate: from meta when recorded, else from the median interval."""
        if "sample_rate_hz" in self.meta:
            return float(self.meta["sample_rate_hz"])
        if self.n_samples < 2:
            return 0.0
        return float(1.0 / np.median(np.diff(self.t)))

    def validate(self) -> None:
        """Raise ValueError naming the first field that breaks the contract."""
        t_len = self.t.shape[0] if self.t.ndim == 1 else -1
        if t_len < 1:
            raise ValueError(f"t must have shape (T,) with T >= 1, got {self.t.shape}")
        if t_len > 1 and not np.all(np.diff(self.t) > 0):
            raise ValueError("t must be strictly increasing")
        if self.pos.ndim != 3 or self.pos.shape[0] != t_len or self.pos.shape[2] != 3:
            raise ValueError(f"pos must have shape (T, N, 3) with T={t_len}, got {self.pos.shape}")
        n = self.pos.shape[1]
        for name, arr, shape in (
            ("vel", self.vel, (t_len, n, 3)),
            ("led", self.led, (t_len, n, 3)),
            ("state", self.state, (t_len, n)),
        ):
            if arr.shape != shape:
                raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
        for name, arr in self.link.items():
            if arr.shape != (n,):
                raise ValueError(f"link[{name!r}] must have shape ({n},), got {arr.shape}")
        if self.targets is not None and self.targets.shape != (n, 3):
            raise ValueError(f"targets must have shape ({n}, 3), got {self.targets.shape}")

    # ---------------------------------------------------------------- queries
    def events_of(self, kind: str) -> list[Event]:
        return [e for e in self.events if e.kind == kind]

    def crashed_ids(self) -> list[int]:
        """Drones whose last recorded state is CRASHED."""
        return [int(i) for i in np.flatnonzero(self.state[-1] == DroneState.CRASHED)]

    # -------------------------------------------------------------------- I/O
    def save(self, path: str | Path) -> Path:
        """Write one compressed ``.npz`` holding every field; :meth:`load` gives it back exactly."""
        path = Path(path)
        arrays = {
            "t": self.t,
            "pos": self.pos,
            "vel": self.vel,
            "led": self.led,
            "state": self.state,
            "header": np.array(json.dumps({
                "format_version": FORMAT_VERSION,
                "meta": self.meta,
                "events": [e.to_dict() for e in self.events],
                "link_names": list(self.link),
            })),
        }
        for name, arr in self.link.items():
            arrays[f"link__{name}"] = arr
        if self.targets is not None:
            arrays["targets"] = self.targets
        def write(tmp: Path) -> None:
            with open(tmp, "wb") as fh:
                np.savez_compressed(fh, **arrays)

        return write_atomic(path, write)  # never leave a half-written recording behind

    @classmethod
    def load(cls, path: str | Path) -> Recording:
        """Read a file written by :meth:`save`; raises ValueError if it is not a recording."""
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as z:
                header = json.loads(str(z["header"]))
                if header.get("format_version") != FORMAT_VERSION:
                    raise ValueError(
                        f"{path}: recording format {header.get('format_version')!r} is not "
                        f"supported (this Showlab reads format {FORMAT_VERSION})")
                return cls(
                    t=z["t"], pos=z["pos"], vel=z["vel"], led=z["led"], state=z["state"],
                    events=[Event.from_dict(e) for e in header["events"]],
                    meta=header["meta"],
                    link={name: z[f"link__{name}"] for name in header["link_names"]},
                    targets=z["targets"] if "targets" in z.files else None,
                )
        except (KeyError, OSError, json.JSONDecodeError) as exc:
            raise ValueError(f"{path} is not a Showlab recording (.npz): {exc}") from exc

    def to_json_dict(self) -> dict[str, Any]:
        """Plain JSON form (lists of numbers) for small shows; floats keep float32 precision."""
        return {
            "format_version": FORMAT_VERSION,
            "t": self.t.tolist(),
            "pos": self.pos.tolist(),
            "vel": self.vel.tolist(),
            "led": self.led.tolist(),
            "state": self.state.tolist(),
            "events": [e.to_dict() for e in self.events],
            "meta": self.meta,
            "link": {k: v.tolist() for k, v in self.link.items()},
            "targets": None if self.targets is None else self.targets.tolist(),
        }

    @classmethod
    def from_json_dict(cls, d: dict[str, Any]) -> Recording:
        return cls(
            t=d["t"], pos=d["pos"], vel=d["vel"], led=d["led"], state=d["state"],
            events=[Event.from_dict(e) for e in d.get("events", [])],
            meta=d.get("meta", {}),
            link={k: np.asarray(v) for k, v in d.get("link", {}).items()},
            targets=d.get("targets"),
        )
