"""``showlab export RECORDING_OR_PLAN --format skybrush-csv|json --out PATH``: a show file.

The input is a recording (``.npz`` or JSON) or a plan JSON (sampled into a recording), told
apart by content; a plan from ``showlab plan`` is its whole flight, takeoff to touchdown, the
same flight and duration as its ``recording.npz`` and ``show.py``. ``skybrush-csv`` writes
the Skybrush CSV ZIP (one ``<name>.csv`` per drone,
``Time [msec],x [m],y [m],z [m],Red,Green,Blue``); ``json`` writes the recording as JSON.
Nothing is written if the export fails. Exit status 0 on success, 2 for bad input.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

EXIT_BAD_INPUT = 2


def register(p: argparse.ArgumentParser) -> None:
    from planner.io import EXPORT_FORMATS

    p.add_argument("input", type=Path, metavar="RECORDING_OR_PLAN",
                   help="recording .npz/.json or plan .json")
    p.add_argument("--format", choices=EXPORT_FORMATS, required=True, help="output format")
    p.add_argument("--out", type=Path, required=True, help="file to write")
    p.set_defaults(func=export)


def export(args: argparse.Namespace) -> int:
    from planner.io import export_show, load_show

    try:
        rec = load_show(args.input)
        args.out.parent.mkdir(parents=True, exist_ok=True)
        export_show(rec, args.out, args.format)
    except (ValueError, OSError) as exc:
        print(f"showlab export: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(f"wrote {args.out} ({args.format}): {rec.n_drones} drones, {rec.n_samples} samples, "
          f"{rec.duration_s:.2f} s")
    return 0
