"""``showlab score RECORDING.npz``: score a recorded show and write its report.json.

Prints the short summary and writes the report (default: ``report.json`` beside the
recording).  Exit status 0 when the report was written (whether the show passed or not),
2 for a missing or unreadable recording or bad options.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pydantic import ValidationError

from planner.limits import ScoringParams
from planner.recording import Recording
from planner.report import build_report

EXIT_BAD_INPUT = 2

#: Command-line option -> ScoringParams field.
_PARAM_OPTIONS = {
    "d_safe": "d_safe_m",
    "sigma": "sigma_m",
    "epsilon": "epsilon",
    "warning": "warning_distance_m",
    "radius": "drone_radius_m",
    "sigma_pos": "sigma_pos_m",
    "tolerance": "completion_tolerance_m",
}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("score", help="score a recording: P_coll, makespan, report.json",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("recording", type=Path, help="a recording saved by showlab (.npz)")
    p.add_argument("--d-safe", type=float, metavar="M", help="safe distance d_safe, m (1.0)")
    p.add_argument("--sigma", type=float, metavar="M", help="seed-model sigma, m (0.1)")
    p.add_argument("--epsilon", type=float, metavar="E", help="P_coll requirement (1e-9)")
    p.add_argument("--warning", type=float, metavar="M", help="hotspot distance, m (2.0)")
    p.add_argument("--radius", type=float, metavar="M", help="drone collision radius, m (0.15)")
    p.add_argument("--sigma-pos", type=float, metavar="M",
                   help="position error std per axis for the Gaussian model, m (0.02)")
    p.add_argument("--tolerance", type=float, metavar="M",
                   help="completion tolerance to the targets, m (0.5)")
    p.add_argument("--out", type=Path, help="report path (default: report.json beside it)")
    p.set_defaults(func=score)


def params_from_args(args: argparse.Namespace) -> ScoringParams:
    """ScoringParams with the given options overriding the defaults (ValueError if invalid)."""
    given = {field: getattr(args, opt) for opt, field in _PARAM_OPTIONS.items()
             if getattr(args, opt) is not None}
    try:
        return ScoringParams(**given)
    except ValidationError as exc:
        err = exc.errors()[0]
        option = next(o for o, f in _PARAM_OPTIONS.items() if f == err["loc"][0])
        raise ValueError(f"--{option.replace('_', '-')}: {err['msg']}") from None


def score(args: argparse.Namespace) -> int:
    path: Path = args.recording
    if not path.is_file():
        print(f"showlab score: no such recording: {path}", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        params = params_from_args(args)
    except ValueError as exc:
        print(f"showlab score: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        recording = Recording.load(path)
    except ValueError as exc:
        message = str(exc) if str(path) in str(exc) else f"{path}: {exc}"
        print(f"showlab score: not a Showlab recording: {message}", file=sys.stderr)
        return EXIT_BAD_INPUT
    out: Path = args.out or path.with_name("report.json")
    if not out.parent.is_dir():
        print(f"showlab score: output folder does not exist: {out.parent}", file=sys.stderr)
        return EXIT_BAD_INPUT
    report = build_report(recording, params)
    report.write(out)
    for line in report.summary_lines():
        print(line)
    print(f"report: {out}")
    return 0
