"""Show files: formations, recordings and plans on disk.

* Formation JSON: :mod:`planner.formation_files` (re-exported here), kept apart so that the
  planner can read formations without importing this module, which reads plans.
* Recording JSON: :meth:`Recording.to_json_dict` (the ``.npz`` is :meth:`Recording.save`).
* Skybrush CSV ZIP: one ``<name>.csv`` per drone with the header
  ``Time [msec],x [m],y [m],z [m],Red,Green,Blue``; times in integer milliseconds, positions
  written to the millimetre, colours 0-255. Import gives a Recording on the union of the
  drones' times (positions interpolated linearly, colours held from the last keyframe).

Anything with a ``to_recording()`` method (a planner ``Plan``) exports by being sampled into
a Recording first. Every writer is atomic: a failed export leaves no half-written file.
"""

from __future__ import annotations

import csv
import io as _io
import json
import re
import zipfile
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from planner.atomic import write_atomic
from planner.formation_files import (
    FORMATION_FORMAT,
    FORMATION_VERSION,
    formation_from_json_dict,
    formation_to_json_dict,
    load_formation,
    read_json,
    save_formation,
)
from planner.recording import DroneState, Recording
from planner.trajectories.plan import PLAN_FORMAT, Plan

__all__ = [
    "EXPORT_FORMATS", "FORMATION_FORMAT", "FORMATION_VERSION", "as_recording", "drone_names",
    "export_show", "export_skybrush_csv", "formation_from_json_dict", "formation_to_json_dict",
    "import_skybrush_csv", "load_formation", "load_recording_json", "load_show",
    "save_formation", "save_recording_json",
]

SKYBRUSH_HEADER = ("Time [msec]", "x [m]", "y [m]", "z [m]", "Red", "Green", "Blue")
EXPORT_FORMATS: tuple[str, ...] = ("skybrush-csv", "json")
#: Imported Skybrush drones at or below this height are marked LANDED, above it FLYING.
LANDED_BELOW_M = 0.05


class Samplable(Protocol):
    """A planned show: anything that can be sampled into a Recording (e.g. a Plan)."""

    def to_recording(self) -> Recording: ...


Show = Recording | Samplable


# ------------------------------------------------------------------------- recordings
def as_recording(show: Show) -> Recording:
    """A Recording as is; a plan (anything with ``to_recording()``) sampled into one."""
    if isinstance(show, Recording):
        return show
    if callable(getattr(show, "to_recording", None)):
        return show.to_recording()
    raise TypeError(f"cannot export a {type(show).__name__}: need a Recording or an object "
                    f"with to_recording()")


def save_recording_json(show: Show, path: str | Path) -> Path:
    """Write a recording (or a sampled plan) as JSON (atomically)."""
    text = json.dumps(as_recording(show).to_json_dict())
    return write_atomic(Path(path), lambda p: p.write_text(text, encoding="utf-8"))


def load_recording_json(path: str | Path) -> Recording:
    path = Path(path)
    return _recording_from_json(path, read_json(path, "recording"))


def _recording_from_json(path: Path, d: Any) -> Recording:
    try:
        return Recording.from_json_dict(d)
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"{path} is not a Showlab recording JSON: {exc}") from exc


# ------------------------------------------------------------------------- Skybrush CSV
def drone_names(n: int) -> list[str]:
    """Default per-drone file stems: ``drone_0001`` ... (1-based, zero-padded, sortable)."""
    width = max(4, len(str(n)))
    return [f"drone_{i + 1:0{width}d}" for i in range(n)]


def _skybrush_csv(t_ms: np.ndarray, pos: np.ndarray, led: np.ndarray) -> str:
    """One drone's CSV text: ``t_ms`` (T,) int, ``pos`` (T, 3) metres, ``led`` (T, 3) uint8.
    Formatted by one C-level ``%`` over all rows (a Python loop per row is far slower)."""
    table = np.column_stack([t_ms, np.round(pos, 3), led]).ravel().tolist()
    rows = ("%d,%.3f,%.3f,%.3f,%d,%d,%d\n" * len(t_ms)) % tuple(table)
    return ",".join(SKYBRUSH_HEADER) + "\n" + rows


def export_skybrush_csv(show: Show, path: str | Path, names: list[str] | None = None) -> Path:
    """Write the Skybrush CSV ZIP: ``<name>.csv`` per drone (names default to
    :func:`drone_names`). Raises ValueError if sample times collide at 1 ms resolution."""
    rec = as_recording(show)
    t_ms = np.rint(rec.t * 1000).astype(np.int64)
    if np.any(np.diff(t_ms) <= 0):
        raise ValueError("sample times closer than 1 ms cannot be written as Skybrush CSV "
                         "(integer milliseconds); resample the recording first")
    if t_ms[0] < 0:
        raise ValueError("Skybrush CSV times must not be negative")
    stems = names or drone_names(rec.n_drones)
    if len(stems) != rec.n_drones or len(set(stems)) != len(stems):
        raise ValueError(f"need {rec.n_drones} distinct drone names, got {len(stems)}")
    pos = np.asarray(rec.pos, dtype=np.float64)

    def write(tmp: Path) -> None:
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            for i, stem in enumerate(stems):
                zf.writestr(f"{stem}.csv", _skybrush_csv(t_ms, pos[:, i], rec.led[:, i]))

    return write_atomic(Path(path), write)


def _natural_key(name: str) -> list[Any]:
    return [int(p) if p.isdigit() else p.lower() for p in re.split(r"(\d+)", name)]


def _read_drone_csv(name: str, text: str) -> np.ndarray:
    """One drone's rows as float64 (K, 7): time ms, x, y, z, r, g, b."""
    rows = list(csv.reader(_io.StringIO(text)))
    header = tuple(c.strip() for c in rows[0]) if rows else ()
    if header != SKYBRUSH_HEADER:
        raise ValueError(f"{name}: header must be {','.join(SKYBRUSH_HEADER)}, "
                         f"got {','.join(header) or 'nothing'}")
    try:
        data = np.array([[float(c) for c in r] for r in rows[1:] if r], dtype=np.float64)
    except ValueError as exc:
        raise ValueError(f"{name}: {exc}") from exc
    if data.ndim != 2 or data.shape[1] != 7 or len(data) == 0:
        raise ValueError(f"{name}: expected rows of 7 numbers after the header")
    if np.any(np.diff(data[:, 0]) <= 0):
        raise ValueError(f"{name}: times must increase row by row")
    return data


def import_skybrush_csv(path: str | Path) -> Recording:
    """Read a Skybrush CSV ZIP into a Recording (drones in natural order of file name;
    ``meta["drone_names"]`` keeps the names)."""
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as zf:
            members = sorted((m for m in zf.namelist()
                              if m.lower().endswith(".csv") and not m.endswith("/")),
                             key=_natural_key)
            tables = [_read_drone_csv(m, zf.read(m).decode("utf-8-sig")) for m in members]
    except (OSError, zipfile.BadZipFile, UnicodeDecodeError) as exc:
        raise ValueError(f"{path} is not a Skybrush CSV ZIP: {exc}") from exc
    if not tables:
        raise ValueError(f"{path}: no .csv files inside")
    t_ms = np.unique(np.concatenate([tab[:, 0] for tab in tables]))
    pos = np.stack([np.column_stack([np.interp(t_ms, tab[:, 0], tab[:, a]) for a in (1, 2, 3)])
                    for tab in tables], axis=1)
    led = np.stack([tab[np.maximum(np.searchsorted(tab[:, 0], t_ms, side="right") - 1, 0), 4:7]
                    for tab in tables], axis=1)
    t = t_ms / 1000.0
    vel = np.gradient(pos, t, axis=0) if len(t) > 1 else np.zeros_like(pos)
    state = np.where(pos[..., 2] > LANDED_BELOW_M, DroneState.FLYING, DroneState.LANDED)
    stems = [Path(m).stem for m in members]
    return Recording(t=t, pos=pos, vel=vel, led=np.clip(np.rint(led), 0, 255), state=state,
                     meta={"source": "skybrush-csv", "file": path.name, "drone_names": stems})


# ------------------------------------------------------------------------- any show
def load_show(path: str | Path) -> Recording:
    """Read a recording ``.npz``, a recording JSON, a plan JSON (sampled) or a Skybrush CSV
    ZIP, told apart by content; ValueError naming the file otherwise."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: no such file")
    if zipfile.is_zipfile(path):
        with zipfile.ZipFile(path) as zf:
            is_npz = any(m.endswith(".npy") for m in zf.namelist())
        return Recording.load(path) if is_npz else import_skybrush_csv(path)
    doc = read_json(path, "recording or plan")
    if isinstance(doc, dict) and doc.get("format") == PLAN_FORMAT:
        try:
            return Plan.from_json_dict(doc).to_recording()
        except (KeyError, TypeError) as exc:
            raise ValueError(f"{path} is not a valid Showlab plan: {exc}") from exc
    if isinstance(doc, dict) and {"t", "pos", "led", "state"} <= doc.keys():
        return _recording_from_json(path, doc)
    raise ValueError(f"{path} is neither a recording nor a plan (\"format\": {PLAN_FORMAT!r})")


def export_show(show: Show, path: str | Path, fmt: str) -> Path:
    """Export in one of :data:`EXPORT_FORMATS`."""
    if fmt == "skybrush-csv":
        return export_skybrush_csv(show, path)
    if fmt == "json":
        return save_recording_json(show, path)
    raise ValueError(f"export format must be one of {', '.join(EXPORT_FORMATS)}, got {fmt!r}")
