"""Image / logo formations: drones on the ink of a picture, coloured like it.

Which pixels are ink (``mode``):

* ``"auto"``: for an image with transparency, the opaque pixels; otherwise every pixel whose
  colour differs from the background (the median colour of the border) by more than
  ``threshold`` (default 60) in some channel — dark or coloured marks on a plain background;
* ``"dark"``: pixels darker than ``threshold`` (default 128) in luminance (transparent pixels
  count as white).
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np
from PIL import Image

from planner.formations.base import Formation
from planner.formations.colors import RGB, WHITE, check_rgb
from planner.formations.raster import (
    OVERSAMPLE,
    Candidates,
    Fill,
    auto_extent_m,
    pixel_centres,
    sample_shape,
    select,
)
from planner.formations.transforms import Plane, Vec3, local_to_world

InkMode = Literal["auto", "dark"]
INK_MODES: tuple[str, ...] = ("auto", "dark")
DEFAULT_THRESHOLD = {"auto": 60.0, "dark": 128.0}


def load_rgba(path: str | Path) -> np.ndarray:
    """The image as uint8 (H, W, 4); raises ValueError if it cannot be read."""
    try:
        with Image.open(path) as img:
            return np.asarray(img.convert("RGBA"))
    except OSError as exc:
        raise ValueError(f"cannot read image {path}: {exc}") from exc


def ink_mask(rgba: np.ndarray, mode: InkMode = "auto",
             threshold: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(ink mask (H, W) bool, colours (H, W, 3) uint8 composited over white)."""
    if mode not in INK_MODES:
        raise ValueError(f"ink mode must be one of {', '.join(INK_MODES)}, got {mode!r}")
    limit = DEFAULT_THRESHOLD[mode] if threshold is None else float(threshold)
    alpha = rgba[..., 3:4].astype(np.float64) / 255
    rgb = rgba[..., :3].astype(np.float64) * alpha + 255 * (1 - alpha)
    if mode == "dark":
        mask = rgb @ np.array([0.299, 0.587, 0.114]) < limit
    elif np.any(rgba[..., 3] < 255):
        mask = rgba[..., 3] >= 128
    else:
        border = np.concatenate([rgb[0], rgb[-1], rgb[:, 0], rgb[:, -1]])
        mask = np.abs(rgb - np.median(border, axis=0)).max(axis=2) > limit
    return mask, np.rint(rgb).astype(np.uint8)


def image(path: str | Path, n: int, spacing_m: float, *, width_m: float | None = None,
          mode: InkMode = "auto", threshold: float | None = None, fill: Fill = "inside",
          use_image_colors: bool = True, color: RGB = WHITE, plane: Plane = "vertical",
          center_m: Vec3 = (0.0, 0.0, 0.0), name: str | None = None) -> Formation:
    """``n`` drones evenly on the ink of the picture at ``path`` (PNG, JPEG ...), the ink's
    bounding box ``width_m`` wide (default: just wide enough for ``n`` drones), each drone
    the colour of its pixel (or ``color`` with ``use_image_colors=False``)."""
    label = name or f"image {Path(path).name}"
    colour = check_rgb(color)
    mask, rgb = ink_mask(load_rgba(path), mode, threshold)
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    if len(rows) == 0:
        raise ValueError(f"{path}: no ink found (mode {mode!r}); try mode='dark' or a "
                         f"different threshold")
    box = (slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1))
    mask, rgb = mask[box], rgb[box]
    height_px, width_px = mask.shape
    ink0 = int(np.count_nonzero(select(mask, fill)))

    def candidates_at(width: float) -> Candidates:
        cols_t = max(1, round(OVERSAMPLE * width / spacing_m))
        rows_t = max(1, round(cols_t * height_px / width_px))
        ys = ((np.arange(rows_t) + 0.5) * height_px / rows_t).astype(np.int64)
        xs = ((np.arange(cols_t) + 0.5) * width_px / cols_t).astype(np.int64)
        picked = select(mask[np.ix_(ys, xs)], fill)
        uv, (r, c) = pixel_centres(picked, width / cols_t)
        return Candidates(uv, rgb[ys[r], xs[c]])

    local, colors = sample_shape(
        label, n, spacing_m, width_m,
        lambda: auto_extent_m(n, spacing_m, ink0, width_px, fill), candidates_at)
    if not use_image_colors or colors is None:
        colors = np.broadcast_to(colour, local.shape)
    return Formation(label, local_to_world(local, plane, center_m), colors)
