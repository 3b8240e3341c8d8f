"""``showlab view SHOW``: look at a recording, plan or formation in the browser.

SHOW is a recording (.npz), a plan (.json) or a formation (.json); the kind is told by the
file's content. ``--export DIR`` writes a static replay instead of serving: open DIR/index.html
(from disk or from any web server; no Python needed to watch). Exit status 0 on success, 2 when
SHOW cannot be read.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from planner.recording import Recording
    from server.viewer.session import ViewerSession

EXIT_BAD_INPUT = 2


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("show", type=Path, help="RECORDING.npz, PLAN.json or FORMATION.json")
    add_viewer_options(p)
    p.add_argument("--fps", type=float, default=None,
                   help="frames per second kept in an export (default 10)")
    p.set_defaults(func=run)


def add_viewer_options(p: argparse.ArgumentParser) -> None:
    """``--port``, ``--host`` and ``--export DIR``: where to serve a view, or write it instead
    (shared with ``showlab learn view``)."""
    p.add_argument("--port", type=int, default=8080, help="viewer port (default 8080)")
    p.add_argument("--host", default="127.0.0.1",
                   help="interface to listen on (default: this machine only)")
    p.add_argument("--export", type=Path, metavar="DIR",
                   help="write a static replay into DIR instead of serving (open DIR/index.html)")


def serve_until_interrupted(session: ViewerSession) -> int:
    """Keep ``session`` served until Ctrl+C (or its close), then close it; exit status 0."""
    try:
        session.wait()
    except KeyboardInterrupt:
        pass
    finally:
        session.close()
    return 0


def run(args: argparse.Namespace) -> int:
    from server.viewer.loading import load_show

    try:
        recording = load_show(args.show)
    except ValueError as exc:
        print(f"showlab view: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.export is not None:
        return _export(recording, args)
    from server.viewer.playback import open_playback

    session = open_playback(recording, host=args.host, port=args.port)
    print(f"viewer: http://localhost:{session.server.get_port()} "
          f"({recording.n_drones} drones, {recording.duration_s:.1f} s; Ctrl+C to quit)")
    return serve_until_interrupted(session)


def _export(recording: Recording, args: argparse.Namespace) -> int:
    from server.viewer.export import DEFAULT_EXPORT_FPS, export_show

    result = export_show(recording, args.export, fps=args.fps or DEFAULT_EXPORT_FPS)
    per_dm = result.bytes_per_drone_minute(recording.n_drones, recording.duration_s)
    rate = "" if per_dm is None else f", {per_dm / 1e3:.1f} kB per drone-minute"
    print(f"wrote {args.export} ({result.frames} frames, {result.scene_bytes / 1e6:.2f} MB "
          f"scene{rate})")
    if result.embedded:
        print(f"watch it: open {result.index_html} in a browser (from disk, or put the folder "
              "on any web server)")
    else:
        print(f"watch it: serve {args.export} over HTTP (python3 -m http.server --directory "
              f"{args.export}) and open its index.html (too large to play from disk)")
    return 0
