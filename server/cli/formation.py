"""``showlab formation KIND [SOURCE] --drones N --spacing S --out F.json``: make a formation.

KIND is one of grid, grid3d, line, ring (circle), polygon, star, heart, sphere, helix, text,
image, mesh, csv. SOURCE is the string for text and the file for image (PNG ...), mesh
(OBJ/STL/GLB) and csv (rows x,y,z[,r,g,b]). Without --size the shape is made just large
enough for N drones at the spacing. Planar shapes stand on a vertical "sky canvas" facing an
audience south of it (--plane horizontal lays them flat; grid is horizontal by default).
The formation is centred on --center (default 0,0,30: 30 m up) and must stay above ground.

Exit status 0 on success, 2 when the formation cannot be made (the message says why, e.g.
the closest pair and the largest N that fits).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

EXIT_BAD_INPUT = 2
DEFAULT_CENTER = (0.0, 0.0, 30.0)
SIZE_HELP = ("pitch (grid, grid3d), length (line), radius (ring, polygon, star, sphere, helix), "
             "height (heart, text), width (image) or longest side (mesh), metres")
KINDS = ("grid", "grid3d", "line", "ring", "circle", "polygon", "star", "heart", "sphere",
         "helix", "text", "image", "mesh", "csv")
NEEDS_SOURCE = {"text": "the text to write", "image": "an image file", "mesh": "a mesh file",
                "csv": "a CSV file of points"}


def _triple(kind: type, what: str):
    def parse(text: str) -> tuple:
        parts = text.split(",")
        try:
            if len(parts) != 3:
                raise ValueError
            return tuple(kind(p) for p in parts)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what} as three comma-separated "
                                             f"numbers, got {text!r}") from None
    return parse


def _gradient(text: str) -> tuple[str, tuple[int, ...], tuple[int, ...]]:
    parts = text.split(":")
    if len(parts) != 3 or parts[0] not in ("x", "y", "z"):
        raise argparse.ArgumentTypeError(f"expected AXIS:R,G,B:R,G,B (e.g. z:0,0,255:255,0,0), "
                                         f"got {text!r}")
    rgb = _triple(int, "a colour")
    return parts[0], rgb(parts[1]), rgb(parts[2])


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("kind", choices=KINDS, help="what to make")
    p.add_argument("source", nargs="?", help="text (text) or file (image, mesh, csv)")
    p.add_argument("--drones", type=int, help="number of drones N (csv: default all rows)")
    p.add_argument("--spacing", type=float, default=2.0, metavar="M",
                   help="minimum distance between drones, m (2.0)")
    p.add_argument("--out", type=Path, required=True, help="formation JSON to write")
    p.add_argument("--size", type=float, metavar="M", help=SIZE_HELP)
    p.add_argument("--height", type=float, metavar="M", help="helix height, m (2 x radius)")
    p.add_argument("--center", type=_triple(float, "the centre"), metavar="X,Y,Z",
                   help="centre of the formation's box, m (0,0,30; csv: kept where it is)")
    p.add_argument("--plane", choices=("vertical", "horizontal"),
                   help="plane of a flat shape (vertical; grid: horizontal)")
    p.add_argument("--columns", type=int, help="grid columns")
    p.add_argument("--sides", type=int, default=5, help="polygon sides (5)")
    p.add_argument("--arms", type=int, default=5, help="star arms (5)")
    p.add_argument("--turns", type=float, default=3.0, help="helix turns (3)")
    p.add_argument("--fill", choices=("inside", "outline"), default="inside",
                   help="text/image: drones inside the shape or on its outline (inside)")
    p.add_argument("--mode", choices=("auto", "dark"), default="auto",
                   help="image: which pixels are ink (auto: differ from the background)")
    p.add_argument("--threshold", type=float, help="image: ink threshold (auto 60, dark 128)")
    p.add_argument("--color", type=_triple(int, "a colour"), default=(255, 255, 255),
                   metavar="R,G,B", help="one colour for every drone (255,255,255)")
    p.add_argument("--gradient", type=_gradient, metavar="AXIS:R,G,B:R,G,B",
                   help="colour gradient along x, y or z (replaces --color/image colours)")
    p.add_argument("--no-image-colors", action="store_true",
                   help="image: use --color instead of the picture's colours")
    p.add_argument("--name", help="formation name (default: the kind)")
    p.set_defaults(func=formation)


def _build(args: argparse.Namespace) -> Any:
    from planner import formations as fm

    kind = "ring" if args.kind == "circle" else args.kind
    if kind in NEEDS_SOURCE and not args.source:
        raise ValueError(f"{kind} needs {NEEDS_SOURCE[kind]} after the kind")
    if kind not in NEEDS_SOURCE and args.source:
        raise ValueError(f"{kind} takes no source argument (got {args.source!r})")
    if kind != "csv" and args.drones is None:
        raise ValueError("--drones N is required")
    common: dict[str, Any] = {"center_m": args.center or DEFAULT_CENTER, "color": args.color}
    if args.name:
        common["name"] = args.name
    flat = {} if args.plane is None else {"plane": args.plane}
    n, s, size = args.drones, args.spacing, args.size
    builders = {
        "grid": lambda: fm.grid(n, s, columns=args.columns, pitch_m=size, **flat, **common),
        "grid3d": lambda: fm.grid3d(n, s, columns=args.columns, pitch_m=size, **common),
        "line": lambda: fm.line(n, s, length_m=size, **flat, **common),
        "ring": lambda: fm.ring(n, s, radius_m=size, **flat, **common),
        "polygon": lambda: fm.polygon(n, s, sides=args.sides, radius_m=size, **flat, **common),
        "star": lambda: fm.star(n, s, arms=args.arms, radius_m=size, **flat, **common),
        "heart": lambda: fm.heart(n, s, height_m=size, **flat, **common),
        "sphere": lambda: fm.sphere(n, s, radius_m=size, **common),
        "helix": lambda: fm.helix(n, s, radius_m=size, height_m=args.height, turns=args.turns,
                                  **common),
        "text": lambda: fm.text(args.source, n, s, height_m=size, fill=args.fill, **flat,
                                **common),
        "image": lambda: fm.image(args.source, n, s, width_m=size, mode=args.mode,
                                  threshold=args.threshold, fill=args.fill,
                                  use_image_colors=not args.no_image_colors, **flat, **common),
        "mesh": lambda: fm.mesh(args.source, n, s, size_m=size, **common),
        "csv": lambda: fm.from_csv(args.source, s, n, color=args.color, name=args.name),
    }
    f = builders[kind]()
    if kind == "csv" and args.center is not None:
        f = fm.center_at(f, args.center)
    if args.gradient:
        f = fm.gradient(f, *args.gradient)
    return f


def formation(args: argparse.Namespace) -> int:
    from planner.formation_files import save_formation

    try:
        f = _build(args)
        low = float(f.points[:, 2].min())
        if low < 0:
            raise ValueError(f"the formation reaches {low:.1f} m below ground; raise it with "
                             f"--center X,Y,Z (its height is {np.ptp(f.points[:, 2]):.1f} m)")
        args.out.parent.mkdir(parents=True, exist_ok=True)
        save_formation(f, args.out)
    except (ValueError, OSError) as exc:
        print(f"showlab formation: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    d, (i, j) = f.min_spacing()
    lo, hi = f.points.min(axis=0), f.points.max(axis=0)
    print(f"wrote {args.out}: {f.name!r}, {len(f)} drones, closest pair {i}-{j} at {d:.3f} m, "
          f"box {np.round(lo, 2).tolist()} .. {np.round(hi, 2).tolist()} m")
    return 0
