"""``showlab plan START.json TARGET.json --out DIR``: plan a whole flight and its script.

START and TARGET are Formation JSON files (e.g. from ``showlab formation``). The flight: every
drone takes off from the simulator's home grid, flies to START (held ``--hold-start`` s), moves
to TARGET with ``--method`` (held ``--hold`` s), flies back over the home grid and lands, all
drones together. With a single show file (``showlab plan SHOW.json --out DIR``) the show's
formations are flown in turn instead (holds and methods from the file).

The default method ``auto`` takes CAPT (all drones fly straight, together) when its exact
closest approach keeps the distance the scoring needs (``--keep``, about 1.64 m), else the
staged method (groups take turns); the summary says which and why. Every method keeps
``--keep`` or refuses with a message saying what to change.

Writes ``DIR/plan.json`` (the plan), ``DIR/recording.npz`` (the plan sampled at --rate),
``DIR/report.json`` (its score) and ``DIR/show.py`` (a client_api script that flies it on the
plan's schedule: ``showlab run DIR/show.py --drones N``), all of one flight with one duration,
and prints the report summary. Nothing is written unless all four are ready.
Exit status 0 when the plan passes its scoring, 1 when no plan could be made or the plan fails
its scoring (the message says what to change; the files are written so you can look), 2 for
bad input.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path
from typing import Any

EXIT_NO_PLAN = 1
EXIT_BAD_INPUT = 2
OUTPUTS = ("plan.json", "recording.npz", "report.json", "show.py")
DEFAULT_HOLD_S = 2.0


def register(p: argparse.ArgumentParser) -> None:
    from planner.trajectories.methods import METHODS

    p.add_argument("files", type=Path, nargs="+", metavar="FILE",
                   help="START.json TARGET.json (formations), or one SHOW.json")
    p.add_argument("--method", choices=METHODS, help="method of the START -> TARGET move "
                   "(default: auto, or the show file's)")
    p.add_argument("--landing", choices=METHODS, help="method of the moves between the home "
                   "grid and the formations (default: auto, or the show file's landing_method)")
    p.add_argument("--hold", type=float, metavar="S",
                   help=f"seconds to hold TARGET ({DEFAULT_HOLD_S:g})")
    p.add_argument("--hold-start", type=float, metavar="S", help="seconds to hold START (0)")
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


def _keep_m(args: argparse.Namespace, params) -> float:
    """The distance every transition keeps (m): ``--keep``, else what ``params`` need."""
    from planner.risk import required_separation_m

    return args.keep if args.keep is not None else required_separation_m(params)


def _method_options(args: argparse.Namespace, keep_m: float) -> dict[str, Any]:
    """Options for every transition (each method takes the ones it knows)."""
    given = {"assignment": args.assignment, "extra": args.extra, "d_safe_m": keep_m,
             "seed": args.seed, "generations": args.generations,
             "population": args.population, "cell_m": args.cell}
    return {k: v for k, v in given.items() if v is not None}


def _load_spec(args: argparse.Namespace):
    """The ShowSpec to plan: the show file, or START then TARGET; ValueError for bad input."""
    from planner.trajectories.show import DEFAULT_METHOD, ShowSpec, ShowStep

    if len(args.files) == 1:
        if args.hold is not None or args.hold_start is not None:
            raise ValueError("--hold and --hold-start are for START TARGET; a show file sets "
                             "each step's hold_s")
        spec = ShowSpec.load(args.files[0])
        if args.landing:
            spec = spec.model_copy(update={"landing_method": args.landing})
        return spec, args.method
    if len(args.files) != 2:
        raise ValueError("give START.json TARGET.json, or a single SHOW.json")
    ground = args.landing or DEFAULT_METHOD
    start, target = args.files
    for option in ("hold", "hold_start"):
        value = getattr(args, option)
        if value is not None and not value >= 0:
            raise ValueError(f"--{option.replace('_', '-')} must be >= 0 s, got {value}")
    steps = [ShowStep(formation=str(start), hold_s=args.hold_start or 0.0, method=ground),
             ShowStep(formation=str(target), hold_s=DEFAULT_HOLD_S if args.hold is None
                      else args.hold, method=args.method or DEFAULT_METHOD)]
    return ShowSpec(name=f"{start.stem} to {target.stem}", steps=steps, landing_method=ground,
                    base_dir="."), None


def _fail(exc: Exception, status: int) -> int:
    message = "; ".join(line.strip() for line in str(exc).splitlines() if line.strip())
    print(f"showlab plan: {message}", file=sys.stderr)
    return status


def flight_lines(plan) -> list[str]:
    """How the flight was planned: one line per transition, then the whole duration."""
    lines = []
    for note in plan.meta.get("transitions", []):
        why = (f" ({note['chosen_because']})" if "chosen_because" in note else
               f" (keeps {note['min_separation_m']:.3f} m)" if "min_separation_m" in note
               else "")
        lines.append(f"  to {note['to']}: {note['method']}, {note['duration_s']:.1f} s{why}")
    return [f"flight: takeoff, {len(lines)} transitions, landing; {plan.duration_s:.1f} s "
            f"from takeoff to touchdown", *lines]


def failures(report, keep_m: float, required_m: float) -> list[str]:
    """What is wrong with a planned flight's ``report`` and what to change (empty: it passes)."""
    from planner.trajectories.capt import capt_spacing_m

    problems = []
    if report.collisions or not report.p_coll_ok:
        sep = report.min_separation_m or 0.0
        pair = report.min_separation_pair
        fix = (f"--keep {keep_m:g} is below the {required_m:.2f} m the scoring needs: drop "
               "--keep" if keep_m < required_m else
               f"use --method auto or staged, or space the formations at least "
               f"{capt_spacing_m(required_m):.2f} m apart (showlab formation --spacing)")
        problems.append(f"drones {pair[0]} and {pair[1]} come {sep:.3f} m apart, closer than "
                        f"the {required_m:.2f} m the scoring needs (max P_coll "
                        f"{report.max_p_coll:.3g} >= epsilon); {fix}" if pair else
                        f"max P_coll {report.max_p_coll:.3g} >= epsilon; {fix}")
    if not (report.speed_within_limits and report.accel_within_limits):
        problems.append("the plan is faster than the drone limits; this is a planner bug, "
                        "please report it with the input files")
    if report.completed is False:
        problems.append(f"drones {report.not_completed[:6]} do not end on the home grid; give "
                        "each drone a target (TARGET needs as many points as START has)")
    return problems


def plan(args: argparse.Namespace) -> int:
    from planner.limits import ScoringParams
    from planner.report import build_report
    from planner.risk import required_separation_m
    from planner.trajectories.script import flyable, script_text
    from planner.trajectories.show import plan_show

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
    keep = _keep_m(args, params)
    try:
        spec, method = _load_spec(args)
    except ValueError as exc:
        return _fail(exc, EXIT_BAD_INPUT)
    try:
        made = plan_show(spec, method=method, **_method_options(args, keep))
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
    print("\n".join([*report.summary_lines(), *flight_lines(made)]))
    print(f"wrote {', '.join(str(args.out / n) for n in OUTPUTS)}")
    problems = failures(report, keep, required_separation_m(params))
    if problems:
        for problem in problems:
            print(f"showlab plan: the plan fails its scoring: {problem}", file=sys.stderr)
        return EXIT_NO_PLAN
    print(f"fly it: showlab run {args.out / 'show.py'} --drones {made.n_drones}")
    return 0
