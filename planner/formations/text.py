"""Text formations: a string rendered with a font, drones spread evenly inside (or along the
outline of) the glyphs.

The font is Pillow's bundled scalable default (``ImageFont.load_default(size=...)``, no
download) unless ``font_path`` names a TrueType/OpenType file. Multi-line text (``"\\n"``)
is centred line by line.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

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

#: Font size used to measure the text before sizing it, pixels.
MEASURE_FONT_PX = 64
FONT_PX_RANGE = (12, 4000)


def _font(font_px: int, font_path: str | Path | None) -> ImageFont.FreeTypeFont:
    if font_path is None:
        return ImageFont.load_default(size=font_px)  # type: ignore[return-value]
    try:
        return ImageFont.truetype(str(font_path), font_px)
    except OSError as exc:
        raise ValueError(f"cannot read font {font_path}: {exc}") from exc


def render_mask(text: str, font_px: int, font_path: str | Path | None = None) -> np.ndarray:
    """The glyphs of ``text`` at ``font_px`` as a bool mask (H, W) cropped to the ink."""
    font = _font(font_px, font_path)
    probe = ImageDraw.Draw(Image.new("L", (1, 1)))
    left, top, right, bottom = probe.multiline_textbbox((0, 0), text, font=font, align="center")
    img = Image.new("L", (right - left + 4, bottom - top + 4), 0)
    ImageDraw.Draw(img).multiline_text((2 - left, 2 - top), text, fill=255, font=font,
                                       align="center")
    mask = np.asarray(img) >= 128
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    if len(rows) == 0:
        raise ValueError(f"text {text!r} has no visible glyphs to place drones on")
    return mask[rows[0]:rows[-1] + 1, cols[0]:cols[-1] + 1]


def text(string: str, n: int, spacing_m: float, *, height_m: float | None = None,
         fill: Fill = "inside", font_path: str | Path | None = None,
         plane: Plane = "vertical", center_m: Vec3 = (0.0, 0.0, 0.0), color: RGB = WHITE,
         name: str | None = None) -> Formation:
    """``n`` drones spelling ``string``, the whole text ``height_m`` tall (default: just tall
    enough for ``n`` drones at ``spacing_m``), evenly spread inside the glyphs or, with
    ``fill="outline"``, along their outlines. Laid on ``plane`` (vertical: reads left to right
    for an audience south of it) centred on ``center_m``."""
    label = name or f"text {string!r}"
    if not string.strip():
        raise ValueError("text must contain at least one visible character")
    colour = check_rgb(color)
    measured = render_mask(string, MEASURE_FONT_PX, font_path)
    ink0 = int(np.count_nonzero(select(measured, fill)))

    def candidates_at(height: float) -> Candidates:
        want_px = OVERSAMPLE * height / spacing_m
        font_px = int(np.clip(round(MEASURE_FONT_PX * want_px / measured.shape[0]),
                              *FONT_PX_RANGE))
        mask = render_mask(string, font_px, font_path)
        return Candidates(pixel_centres(select(mask, fill), height / mask.shape[0])[0])

    local, _ = sample_shape(
        label, n, spacing_m, height_m,
        lambda: auto_extent_m(n, spacing_m, ink0, measured.shape[0], fill), candidates_at)
    return Formation(label, local_to_world(local, plane, center_m),
                     np.broadcast_to(colour, local.shape))
