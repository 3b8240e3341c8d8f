"""Files the studio makes formations from: an image, a mesh or a CSV of points.

An upload is checked before anything is kept: its kind's size limit, its file name's
extension, and a full read by the planner's own reader (``load_rgba`` with a pixel limit,
``load_mesh``, ``read_points``) — so a file the generator could not read is refused with the
reader's message and nothing is stored. A good file is stored once per user, content-addressed:
``<data>/uploads/<user id>/<kind>/<sha256><ext>``, and its id ``<sha256><ext>`` is what the
generator parameters name (``upload``). Another user's id names no file of yours.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from PIL import Image

from planner.formations.image import load_rgba
from planner.formations.mesh import load_mesh
from planner.formations.points_csv import read_points
from server.errors import InvalidInput, TooLarge

#: Largest picture, pixels (a decompression bomb is refused before it is decoded).
MAX_IMAGE_PIXELS = 4096 * 4096
MIB = 1024 * 1024


def _image(path: Path) -> str:
    try:
        with Image.open(path) as img:
            width, height = img.size
            kind = img.format
    except (OSError, Image.DecompressionBombError) as exc:
        raise ValueError(f"not a picture Showlab can read ({exc})") from None
    if width * height > MAX_IMAGE_PIXELS:
        raise ValueError(f"the picture is {width} x {height} pixels; at most "
                         f"{MAX_IMAGE_PIXELS // 1_000_000} megapixels are accepted")
    load_rgba(path)
    return f"{kind} picture, {width} x {height} pixels"


def _mesh(path: Path) -> str:
    model = load_mesh(path)
    return f"mesh of {len(model.faces)} faces, {len(model.vertices)} vertices"


def _csv(path: Path) -> str:
    points, colors = read_points(path)
    return f"{len(points)} points" + (" with colours" if colors is not None else "")


@dataclass(frozen=True)
class UploadKind:
    """``read(path)`` raises ValueError for a file it cannot use, else describes it."""

    extensions: tuple[str, ...]
    max_bytes: int
    read: Callable[[Path], str]


KINDS = {
    "image": UploadKind((".png", ".jpg", ".jpeg", ".gif", ".bmp", ".webp"), 2 * MIB, _image),
    "mesh": UploadKind((".obj", ".stl", ".glb", ".ply", ".off"), 3 * MIB, _mesh),
    "csv": UploadKind((".csv", ".txt"), 1 * MIB, _csv),
}


@dataclass(frozen=True)
class Upload:
    id: str
    kind: str
    filename: str
    size_bytes: int
    description: str


def folder(data_dir: Path, user_id: int, kind: str) -> Path:
    return data_dir / "uploads" / str(user_id) / kind


def store(data_dir: Path, user_id: int, kind: str, filename: str, data: bytes) -> Upload:
    """Check ``data`` as a file of ``kind`` named ``filename`` and keep it; InvalidInput
    (wrong type, unreadable) or TooLarge, with nothing stored, otherwise."""
    spec = KINDS[kind]
    ext = Path(filename).suffix.lower()
    if ext not in spec.extensions:
        raise InvalidInput(f"{filename!r} is not a {kind} file: use one of "
                           f"{', '.join(spec.extensions)}", {"field": "file"})
    if len(data) > spec.max_bytes:
        raise TooLarge(f"{filename!r} is {len(data) / MIB:.1f} MiB; a {kind} file may be at "
                       f"most {spec.max_bytes // MIB} MiB", {"max_bytes": spec.max_bytes})
    if not data:
        raise InvalidInput(f"{filename!r} is empty", {"field": "file"})
    target_dir = folder(data_dir, user_id, kind)
    target_dir.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=".partial-", suffix=ext, dir=target_dir)
    tmp = Path(tmp_name)
    try:
        with os.fdopen(fd, "wb") as out:
            out.write(data)
        try:
            description = spec.read(tmp)
        except ValueError as exc:
            message = str(exc).replace(str(tmp), repr(filename))
            raise InvalidInput(f"{filename!r} cannot be used: {message}",
                               {"field": "file"}) from None
        upload_id = hashlib.sha256(data).hexdigest() + ext
        tmp.replace(target_dir / upload_id)
    finally:
        tmp.unlink(missing_ok=True)
    return Upload(upload_id, kind, filename, len(data), description)


def find(data_dir: Path, user_id: int, kind: str, upload_id: str) -> Path | None:
    """The stored file of ``upload_id`` (an id the generator models validated), or None."""
    path = folder(data_dir, user_id, kind) / upload_id
    return path if path.is_file() else None
