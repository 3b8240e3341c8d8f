"""An assignment's grading report as data: who submitted, who passes the safety requirement,
the key figures of each student's counted submission, the most common failure reasons, and
the similarity pairs. Read through the domain layer; no HTTP here.

Per student (course role student) the counted submission is the gradebook's
(``server.accounts.gradebook``: the best or the latest, as the assignment's ``score_policy``
says); its *counted runs*
are those its score counts (``server.accounts.scores``: the test scenarios, else the
validation ones). Over those runs: ``max_p_coll`` is the largest, ``min_separation_m`` the
smallest, ``makespan_m`` the largest, ``collisions`` the sum. **Safe** means every counted
run has a report with ``max_p_coll < epsilon`` and no collision (a run without a report — the
script failed before flying — is not safe).

Failure reasons: every counted run's failed rubric criterion (by criterion name, with the
first message seen) and every run that could not be graded (by its ``failure_reason``),
counted over the students' counted runs, most common first.
"""

from __future__ import annotations

import csv
import io
from collections import Counter
from dataclasses import dataclass, field

from sqlalchemy import select
from sqlalchemy.orm import Session as DbSession
from sqlalchemy.orm import selectinload

from server.accounts.gradebook import Entry, build_gradebook
from server.accounts.regrade import latest_submissions
from server.accounts.scores import current_runs
from server.db.models import (
    Assignment,
    Course,
    Run,
    RunStatus,
    ScenarioVisibility,
    Submission,
    User,
)
from server.grading.similarity import Pair, Script, compare

TOP_REASONS = 8
#: Similarity pairs below this score are not listed unless asked (the JSON route's default).
DEFAULT_THRESHOLD = 0.5


@dataclass(frozen=True)
class StudentLine:
    user: User
    section: str
    entry: Entry | None
    submissions: int
    runs: list[Run] = field(default_factory=list)
    max_p_coll: float | None = None
    min_separation_m: float | None = None
    makespan_m: float | None = None
    collisions: int | None = None
    safe: bool | None = None  # None: nothing graded yet


@dataclass(frozen=True)
class Reason:
    kind: str  # "criterion" or "run"
    name: str
    example: str
    count: int


@dataclass(frozen=True)
class Report:
    assignment: Assignment
    epsilon: float
    lines: list[StudentLine]
    reasons: list[Reason]

    @property
    def submitted(self) -> int:
        return sum(1 for s in self.lines if s.submissions)

    @property
    def graded(self) -> list[StudentLine]:
        return [s for s in self.lines if s.entry is not None]

    @property
    def safe(self) -> int:
        return sum(1 for s in self.lines if s.safe)


def counted(runs: list[Run]) -> list[Run]:
    tests = [r for r in runs if r.visibility == ScenarioVisibility.TEST]
    return tests or runs


def figures(runs: list[Run], epsilon: float) -> dict:
    """The key figures over ``runs`` (module docstring); all None without a report."""
    reports = [r.report for r in runs if r.report is not None]
    if not runs or not reports:
        return dict(safe=False if runs else None)
    seps = [x["min_separation_m"] for x in reports if x.get("min_separation_m") is not None]
    p = max(x["max_p_coll"] for x in reports)
    hits = sum(int(x["collisions"]) for x in reports)
    return dict(max_p_coll=p, min_separation_m=min(seps) if seps else None,
                makespan_m=max(x["makespan_m"] for x in reports), collisions=hits,
                safe=len(reports) == len(runs) and p < epsilon and hits == 0)


def failure_reasons(lines: list[StudentLine], top: int = TOP_REASONS) -> list[Reason]:
    counts: Counter[tuple[str, str]] = Counter()
    examples: dict[tuple[str, str], str] = {}
    for line in lines:
        for run in line.runs:
            if run.status == RunStatus.FAILED:
                key = ("run", run.failure_reason or "could not be graded")
                counts[key] += 1
                examples.setdefault(key, key[1])
            for c in run.criteria or []:
                if not c["passed"]:
                    key = ("criterion", c["name"])
                    counts[key] += 1
                    examples.setdefault(key, c["message"])
    return [Reason(kind, name, examples[kind, name], n)
            for (kind, name), n in counts.most_common(top)]


def build_report(db: DbSession, course: Course, row: Assignment) -> Report:
    book = build_gradebook(db, course)
    epsilon = float(row.spec["constraints"]["epsilon"])
    subs = {s.id: s for s in db.scalars(
        select(Submission).where(Submission.assignment_id == row.id)
        .options(selectinload(Submission.runs)))}
    per_user = Counter(s.user_id for s in subs.values())
    lines = []
    for user, section in book.students:
        entry = book.entries.get((user.id, row.id))
        runs = counted(current_runs(subs[entry.submission_id])) if entry else []
        lines.append(StudentLine(user, section, entry, per_user[user.id], runs,
                                 **figures(runs, epsilon)))
    return Report(row, epsilon, lines, failure_reasons(lines))


def similar_pairs(db: DbSession, row: Assignment, starter: str,
                  threshold: float) -> list[Pair]:
    """Pairs of submitters whose latest scripts share code, at least ``threshold``
    (``server.grading.similarity``; the starter is boilerplate)."""
    latest = latest_submissions(db, row)
    names = dict(db.execute(select(User.id, User.username)
                            .where(User.id.in_({s.user_id for s in latest}))).all())
    return compare([Script(s.id, names[s.user_id], s.script) for s in latest], starter,
                   threshold=threshold)


CSV_COLUMNS = ("username", "name", "section", "submissions", "version", "late_days",
               "raw_score", "adjustment", "score", "max_score", "safe", "max_p_coll",
               "min_separation_m", "makespan_m", "collisions")


def report_csv(report: Report) -> str:
    """The per-student table as CSV (one row per student; empty cells when not graded)."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)

    def cell(v: object) -> object:
        return "" if v is None else v

    for s in report.lines:
        e = s.entry
        writer.writerow([s.user.username, s.user.display_name, s.section, s.submissions,
                         *(cell(x) for x in ((e.version, e.late_days, round(e.raw, 4),
                                              e.adjustment, round(e.score, 4)) if e else
                                             (None,) * 5)),
                         report.assignment.max_score, cell(s.safe), cell(s.max_p_coll),
                         cell(s.min_separation_m), cell(s.makespan_m), cell(s.collisions)])
    return out.getvalue()
