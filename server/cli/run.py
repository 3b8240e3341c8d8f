"""``showlab run SCRIPT``: fly a student script on the embedded simulator and score it.

Writes ``OUT/recording.npz`` and ``OUT/report.json`` and prints a short summary. Exit status
0 when the script ran (even if drones crashed), 1 when the script itself failed (its traceback,
limited to the student's lines, is printed) or was stopped by the show's time limit or the
wall-clock limit (then the show lands the drones still flying before it ends), 2 for bad
options. A script that makes no show call for a while (a loop waiting for show time that only
moves when the script calls the show) gets a message naming the line it is on.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from client_api.show import Show
from server.runner.inprocess import fly_script
from server.runner.watch import DEFAULT_SPIN_WARNING_S

EXIT_SCRIPT_FAILED = 1
EXIT_BAD_USAGE = 2


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("script", type=Path, help="the student's Python script")
    p.add_argument("--drones", type=int, help="number of drones (default: SHOWLAB_DRONES or 1)")
    p.add_argument("--seed", type=int, help="random seed (same seed, same recording)")
    p.add_argument("--fidelity", choices=("dynamic", "kinematic"),
                   help="dynamic: rigid-body quadrotors (default); kinematic: for huge shows")
    p.add_argument("--loss", type=float, help="radio packet loss probability, 0..1")
    p.add_argument("--latency-ms", type=float, help="radio latency, milliseconds")
    p.add_argument("--time-limit", type=float, help="show time limit, seconds")
    p.add_argument("--wall-limit", type=float, metavar="S",
                   help="stop the script after S seconds of wall-clock time (default: none)")
    p.add_argument("--spin-warning", type=float, metavar="S", default=DEFAULT_SPIN_WARNING_S,
                   help="warn when the script has not called the show for S wall-clock seconds "
                        f"(default {DEFAULT_SPIN_WARNING_S:g}; 0: never)")
    p.add_argument("--out", type=Path, help="output folder (default: runs/SCRIPT_NAME)")
    p.add_argument("--view", action="store_true",
                   help="watch the show live in the browser, then keep it for playback")
    p.add_argument("--port", type=int, default=8080, help="viewer port with --view")
    p.set_defaults(func=run)


def _config_from_args(args: argparse.Namespace):
    """EngineConfig from the environment, with command-line options taking precedence."""
    from server.sim.config import EngineConfig

    env = dict(os.environ)
    for option, var in (("drones", "SHOWLAB_DRONES"), ("seed", "SHOWLAB_SEED"),
                        ("fidelity", "SHOWLAB_FIDELITY"), ("loss", "SHOWLAB_LOSS"),
                        ("latency_ms", "SHOWLAB_LATENCY_MS"), ("time_limit", "SHOWLAB_TIME_LIMIT")):
        value = getattr(args, option)
        if value is not None:
            env[var] = str(value)
    config = EngineConfig.from_env(env)
    if args.view:
        config = config.model_copy(update={"realtime_factor": 1.0})
    return config


def run(args: argparse.Namespace) -> int:
    script: Path = args.script
    if not script.is_file():
        print(f"showlab run: no such script: {script}", file=sys.stderr)
        return EXIT_BAD_USAGE
    try:
        config = _config_from_args(args)
        if args.wall_limit is not None and not args.wall_limit > 0:
            raise ValueError(f"--wall-limit must be a positive number of seconds, got "
                             f"{args.wall_limit:g}")
        if not args.spin_warning >= 0:
            raise ValueError(f"--spin-warning must be 0 (never) or a number of seconds, got "
                             f"{args.spin_warning:g}")
    except ValueError as exc:
        print(f"showlab run: {exc}", file=sys.stderr)
        return EXIT_BAD_USAGE
    out_dir: Path = args.out or Path("runs") / script.stem

    show = Show.from_config(config)
    live = _start_live_view(show, config, args.port) if args.view else None
    flown = fly_script(script, show, wall_limit_s=args.wall_limit,
                       spin_warning_s=args.spin_warning or None)
    outcome, recording = flown.outcome, flown.recording
    if not outcome.ok:
        print(f"\nYour script stopped with an error:\n\n{outcome.traceback_text}", file=sys.stderr)

    from planner.report import build_report

    out_dir.mkdir(parents=True, exist_ok=True)
    recording.save(out_dir / "recording.npz")
    report = build_report(recording)
    report.write(out_dir / "report.json")
    print("\n".join(report.summary_lines()))
    print(f"wrote {out_dir / 'recording.npz'} and {out_dir / 'report.json'}")
    if live is not None:
        live.switch_to_playback(recording, report)
        print(f"viewer: http://localhost:{live.port} keeps the show for playback: press Play to "
              "watch it again (Ctrl+C to quit)", flush=True)
        live.serve_forever()
    return 0 if outcome.ok else EXIT_SCRIPT_FAILED


def _start_live_view(show: Show, config, port: int):
    """Open the browser view before the script runs; frames arrive at the record rate."""
    from server.viewer.live import LiveView

    live = LiveView(show.n_drones, port=port, geofence=config.geofence,
                    obstacles=config.world_obstacles)
    show.transport.engine.add_frame_listener(live.on_frame)
    print(f"viewer: open http://localhost:{live.port} -- the show starts when the page opens "
          "(Ctrl+C to quit)", flush=True)
    try:
        live.wait_for_client()
    except KeyboardInterrupt:
        live.close()
        raise SystemExit("showlab run: stopped before the show started") from None
    return live
