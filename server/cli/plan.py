"""``showlab plan START.json TARGET.json --method NAME --out DIR``: plan a transition.

START and TARGET are Formation JSON files (e.g. from ``showlab formation``). With a single
show file (``showlab plan SHOW.json --out DIR``) the whole show is planned: takeoff from the
ground grid, every formation in turn, landing.

Writes ``DIR/plan.json`` (the plan), ``DIR/recording.npz`` (the plan sampled at --rate),
``DIR/report.json`` (its score) and ``DIR/show.py`` (a client_api script that flies it:
``showlab run DIR/show.py --drones N``), and prints the report summary. Nothing is written
unless all four are ready. Exit status 0 on success, 1 when no plan could be made, 2 for bad
input.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

EXIT_NO_PLAN = 1
EXIT_BAD_INPUT = 2
OUTPUTS = ("plan.json", "recording.npz", "report.json", "show.py")


def register(sub: argparse._SubParsersAction) -> None:
    from planner.trajectories.methods import METHODS

    p = sub.add_parser("plan", help="plan a transition (or a whole show) and its script",
                       description=__doc__)
    p.add_argument("files", type=Path, nargs="+", metavar="FILE",
                   help="START.json TARGET.json (formations), or one SHOW.json")
    p.add_argument("--method", choices=METHODS, help="planning method (default: capt, or the "
                   "show file's)")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--d-safe", type=float, metavar="M",
                   help="the scoring's safe distance d_safe, m (1.0)")
    p.add_argument("--keep", type=float, metavar="M",
                   help="distance the plan keeps between drones, m (default: what the scoring "
                   "needs for P_coll < epsilon, about 1.64 m)")
    p.add_argument("--assignment", choices=("min_sum_squares", "bottleneck", "greedy"),
                   help="who flies to which target (default: min_sum_squares)")
    p.add_argument("--extra", choices=("hold", "land"),
                   help="drones left without a target (more drones than targets) hold where "
                   "they are (default) or land")
    p.add_argument("--seed", type=int, help="random seed (genetic)")
    p.add_argument("--generations", type=int, help="generations (genetic, 60)")
    p.add_argument("--population", type=int, help="population size (genetic, 40)")
    p.add_argument("--cell", type=float, metavar="M", help="grid cell size, m (astar)")
    p.add_argument("--rate", type=float, default=25.0, help="recording sample rate, Hz (25)")
    p.set_defaults(func=plan)


def _method_options(args: argparse.Namespace, method: str, params) -> dict[str, Any]:
    from planner.trajectories.goals import keep_apart_m

    keep = args.keep
    if keep is None and args.d_safe is not None:
        keep = keep_apart_m(None, params)
    given = {"assignment": args.assignment, "extra": args.extra,
             "d_safe_m": None if method == "capt" else keep}
    if method == "genetic":
        given |= {"seed": args.seed, "generations": args.generations,
                  "population": args.population}
    if method == "astar":
        given["cell_m"] = args.cell
    return {k: v for k, v in given.items() if v is not None}


def _load_inputs(args: argparse.Namespace):
    """``(show_spec, None, None)`` or ``(None, start, target)``; ValueError for bad files."""
    from planner import io
    from planner.trajectories.show import ShowSpec

    if len(args.files) == 1:
        return ShowSpec.load(args.files[0]), None, None
    if len(args.files) != 2:
        raise ValueError("give START.json TARGET.json, or a single SHOW.json")
    start, target = (io.load_formation(f) for f in args.files)
    return None, start, target


def _make_plan(args: argparse.Namespace, params, spec, start, target):
    from planner.trajectories import plan_show, plan_transition

    if spec is not None:
        method = args.method or spec.method
        return plan_show(spec, method=method, **_method_options(args, method, params))
    method = args.method or "capt"
    plan = plan_transition(method, start.points, target.points,
                           **_method_options(args, method, params))
    goal_of = np.asarray(plan.meta["goal_of"])
    arrived = np.where((goal_of >= 0)[:, None], target.colors[np.maximum(goal_of, 0)],
                       start.colors)
    return plan.with_leds([plan.times[0], plan.times[-1]], [start.colors, arrived])


def _fail(exc: Exception, status: int) -> int:
    message = "; ".join(line.strip() for line in str(exc).splitlines() if line.strip())
    print(f"showlab plan: {message}", file=sys.stderr)
    return status


def plan(args: argparse.Namespace) -> int:
    from planner.limits import ScoringParams
    from planner.report import build_report
    from planner.trajectories.script import flyable, script_text

    for f in args.files:
        if not f.is_file():
            print(f"showlab plan: no such file: {f}", file=sys.stderr)
            return EXIT_BAD_INPUT
    if args.out.exists() and not args.out.is_dir():
        print(f"showlab plan: --out {args.out} exists and is not a folder", file=sys.stderr)
        return EXIT_BAD_INPUT
    for option in ("d_safe", "keep", "cell", "rate"):
        value = getattr(args, option)
        if value is not None and not value > 0:
            print(f"showlab plan: --{option.replace('_', '-')} must be > 0, got {value}",
                  file=sys.stderr)
            return EXIT_BAD_INPUT
    params = ScoringParams() if args.d_safe is None else ScoringParams(d_safe_m=args.d_safe)
    try:
        inputs = _load_inputs(args)
    except ValueError as exc:
        return _fail(exc, EXIT_BAD_INPUT)
    try:
        made = _make_plan(args, params, *inputs)
        recording = made.sample(args.rate)
        report = build_report(recording, params)
        script = script_text(flyable(made))
    except (ValueError, TypeError) as exc:
        return _fail(exc, EXIT_BAD_INPUT if isinstance(exc, TypeError) else EXIT_NO_PLAN)
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=args.out, prefix=".plan-") as tmp:
        staging = Path(tmp)
        made.save(staging / "plan.json")
        recording.save(staging / "recording.npz")
        report.write(staging / "report.json")
        (staging / "show.py").write_text(script)
        for name in OUTPUTS:
            (staging / name).replace(args.out / name)
    print("\n".join(report.summary_lines()))
    print(f"wrote {', '.join(str(args.out / n) for n in OUTPUTS)}")
    print(f"fly it: showlab run {args.out / 'show.py'} --drones {made.n_drones}")
    return 0

