"""Small source files the studio's uploads take: a logo picture, a box mesh, a CSV of points."""

from __future__ import annotations

import io

import numpy as np
import trimesh
from PIL import Image


def logo_png(size: int = 64) -> bytes:
    """A red disc and a blue bar on white: two colours of ink on a plain background."""
    yy, xx = np.mgrid[:size, :size]
    rgb = np.full((size, size, 3), 255, dtype=np.uint8)
    rgb[(xx - size / 3) ** 2 + (yy - size / 2) ** 2 < (size / 4) ** 2] = (220, 30, 30)
    rgb[size // 4: 3 * size // 4, 2 * size // 3: 2 * size // 3 + size // 8] = (30, 60, 220)
    out = io.BytesIO()
    Image.fromarray(rgb).save(out, format="PNG")
    return out.getvalue()


def blank_png(size: int = 32) -> bytes:
    """Plain white: no ink to put drones on."""
    out = io.BytesIO()
    Image.new("RGB", (size, size), (255, 255, 255)).save(out, format="PNG")
    return out.getvalue()


def box_stl() -> bytes:
    return trimesh.creation.box(extents=(1.0, 1.0, 1.0)).export(file_type="stl")


def points_csv(n: int = 12, pitch_m: float = 3.0) -> bytes:
    """A header and ``n`` rows x,y,z,r,g,b on a line ``pitch_m`` apart, 20 m up."""
    rows = ["x,y,z,r,g,b"] + [f"{k * pitch_m},0,20,{(20 * k) % 256},100,200" for k in range(n)]
    return ("\n".join(rows) + "\n").encode()
