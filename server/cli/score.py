"""``showlab score RECORDING.npz``: score a recorded show and write its report.json.

Prints the short summary and writes the report beside the recording: ``report.json`` when
there is none yet, else under a new name (``report-2.json``, ``report-3.json``, ...) so that the
report of the run is never replaced by a re-score with other parameters; ``--overwrite``
replaces ``report.json``, ``--out PATH`` writes exactly there.

Exit status: 0 when the show passed (max P_coll below epsilon), 1 when it failed, 2 for a
missing or unreadable recording or bad options (no report is written then).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pydantic import ValidationError

from planner.limits import ScoringParams
from planner.recording import Recording

EXIT_FAILED = 1
EXIT_BAD_INPUT = 2
REPORT_NAME = "report.json"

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


def register(p: argparse.ArgumentParser) -> None:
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
    p.add_argument("--out", type=Path,
                   help="report path (default: report.json beside the recording, or the next "
                   "free report-N.json when that exists)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace report.json beside the recording")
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


def default_report_path(recording: Path, overwrite: bool = False) -> Path:
    """``report.json`` beside ``recording`` if it is free (or ``overwrite``), else the first free
    ``report-N.json``, N = 2, 3, ..."""
    first = recording.with_name(REPORT_NAME)
    if overwrite or not first.exists():
        return first
    n = 2
    while (candidate := first.with_name(f"{first.stem}-{n}{first.suffix}")).exists():
        n += 1
    return candidate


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
    if args.out is not None and args.overwrite:
        print("showlab score: give --out or --overwrite, not both", file=sys.stderr)
        return EXIT_BAD_INPUT
    out: Path = args.out or default_report_path(path, args.overwrite)
    if not out.parent.is_dir():
        print(f"showlab score: output folder does not exist: {out.parent}", file=sys.stderr)
        return EXIT_BAD_INPUT
    from planner.report import build_report  # here: scipy's import is not the parser's cost

    report = build_report(recording, params)
    report.write(out)
    for line in report.summary_lines():
        print(line)
    print(f"report: {out}")
    return 0 if report.p_coll_ok else EXIT_FAILED
