"""``showlab grade ASSIGNMENT SCRIPT... --out DIR``: grade scripts offline, as the server would.

ASSIGNMENT is a folder holding assignment.yaml, or the slug of one under ./assignments. Each
script is flown in every scenario in the same sandbox, scored and graded with the same
rubric as on the course server. Written under DIR:

    grades.csv                              one row per script: name, score, max, per criterion
    <script>/grade.json                     scenarios, criteria, score (GradeResult)
    <script>/<scenario>/report.json         the report of each scenario
    <script>/<scenario>/recording.npz       the recording of each scenario

Exit status: 0 when every script was graded (whatever its score), 1 when the sandbox could
not start on this machine, 2 for bad input (a bad assignment, a missing script, a bad mode).
"""

from __future__ import annotations

import argparse
import csv
import io
import re
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from planner.atomic import write_atomic

if TYPE_CHECKING:  # the grader (simulator, scoring, sandbox) loads when a grade runs
    from server.grading.grade import Graded
    from server.grading.loader import LoadedAssignment

EXIT_MACHINE = 1
EXIT_BAD_INPUT = 2
ASSIGNMENTS_DIR = Path("assignments")
CSV_NAME = "grades.csv"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("assignment", help="an assignment folder, or a slug under ./assignments")
    p.add_argument("scripts", nargs="+", type=Path, metavar="SCRIPT", help="student scripts")
    p.add_argument("--out", type=Path, required=True, metavar="DIR",
                   help="folder for the reports and grades.csv (created)")
    p.add_argument("--mode", choices=("auto", "bubblewrap", "rlimits"), default="auto",
                   help="sandbox: bubblewrap where it works else rlimits (auto, default), "
                   "bubblewrap or fail, or rlimits only")
    p.set_defaults(func=run_grade)


def resolve_assignment(name: str) -> Path:
    """A folder as given, else ``./assignments/<name>``."""
    path = Path(name)
    if (path / "assignment.yaml").is_file() or path.is_dir():
        return path
    return ASSIGNMENTS_DIR / name


def run_grade(args: argparse.Namespace) -> int:
    from server.grading.grade import grade
    from server.grading.loader import AssignmentFileError, load_assignment
    from server.runner.sandbox import SandboxStartError, SandboxUnavailable

    try:
        loaded = load_assignment(resolve_assignment(args.assignment))
    except AssignmentFileError as exc:
        print(f"showlab grade: bad assignment:\n{exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    missing = [str(s) for s in args.scripts if not s.is_file()]
    names = [folder_name(s) for s in args.scripts]
    if missing:
        print(f"showlab grade: no such script: {', '.join(missing)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if len(set(names)) != len(names):
        print("showlab grade: two scripts would share a report folder "
              f"({', '.join(sorted({n for n in names if names.count(n) > 1}))}); rename one",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    graded: list[Graded] = []
    for script, name in zip(args.scripts, names, strict=True):
        try:
            result = grade(loaded, script.read_text(encoding="utf-8"), script.name, args.mode)
        except (SandboxStartError, SandboxUnavailable) as exc:
            print(f"showlab grade: the sandbox could not run {script}: {exc}", file=sys.stderr)
            return EXIT_MACHINE
        write_artefacts(args.out / name, result)
        graded.append(result)
        print(f"graded {script}: {result.result.score:.1f} / {result.result.max_score:g}",
              file=sys.stderr)
    write_csv(args.out / CSV_NAME, loaded, graded)
    print(table(csv_rows(loaded, graded)))
    return 0


def folder_name(script: Path) -> str:
    """The report folder of a script: its file name without ``.py``, made path-safe."""
    return re.sub(r"[^A-Za-z0-9_.-]", "_", script.stem) or "script"


def write_artefacts(folder: Path, graded: Graded) -> None:
    """grade.json, and each scenario's report.json and recording.npz (atomically)."""
    for name, run in graded.runs.items():
        (folder / name).mkdir(parents=True, exist_ok=True)
        run.report.write(folder / name / "report.json")
        run.recording.save(folder / name / "recording.npz")
    text = graded.result.model_dump_json(indent=2)
    write_atomic(folder / "grade.json", lambda tmp: tmp.write_text(text, encoding="utf-8"))


def csv_rows(loaded: LoadedAssignment, graded: list[Graded]) -> list[list[str]]:
    """Header and one row per script: script, score, max_score, then each criterion's points."""
    rubric = [c.name for c in loaded.spec.rubric]
    rows = [["script", "score", "max_score", *rubric]]
    for g in graded:
        points = {c.name: c.points for c in g.result.criteria}
        rows.append([g.result.script, f"{g.result.score:.2f}", f"{g.result.max_score:g}",
                     *(f"{points[n]:.2f}" for n in rubric)])
    return rows


def write_csv(path: Path, loaded: LoadedAssignment, graded: list[Graded]) -> None:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(csv_rows(loaded, graded))
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, lambda tmp: tmp.write_text(buf.getvalue(), encoding="utf-8"))


def table(rows: list[list[str]]) -> str:
    """Rows as an aligned table for the terminal (first column left, the rest right)."""
    widths = [max(len(r[k]) for r in rows) for k in range(len(rows[0]))]
    return "\n".join("  ".join(c.ljust(w) if k == 0 else c.rjust(w)
                               for k, (c, w) in enumerate(zip(r, widths, strict=True)))
                     for r in rows)
