"""A submission's score from its runs, and what of a run its viewer may see.

Score (points, in ``[0, max_score]`` before adjustments): the mean of the *counted* runs'
scores — the ``test`` scenarios, or the ``validation`` ones when the assignment has none, as
``server.grading.grade`` counts them; a run that could not grade counts 0 — times the late
factor, plus the manual adjustments' points. It exists once every run has finished.
A student sees a ``test`` run's score only when ``scores_visible``, and never its criteria,
report or recording.

Only the *current* runs count: the batch queued last (a submission's runs are queued
together, one per scenario, with one ``queued_at``; a regrade queues a new batch). Earlier
batches stay as history.
"""

from __future__ import annotations

from dataclasses import dataclass

from server.accounts.assignments import late_factor, scores_visible
from server.db.models import Assignment, Run, RunStatus, ScenarioVisibility, Submission

FINISHED = frozenset({RunStatus.DONE, RunStatus.FAILED, RunStatus.TIMED_OUT,
                      RunStatus.CANCELLED})


@dataclass(frozen=True)
class SubmissionScore:
    #: ``queued`` (no run started), ``running``, or ``done`` (every run finished).
    status: str
    raw: float | None
    score: float | None


def hidden_from(staff: bool, run: Run) -> bool:
    """A test run's details are hidden from students."""
    return not staff and run.visibility == ScenarioVisibility.TEST


def run_score_visible(row: Assignment, staff: bool, run: Run) -> bool:
    return not hidden_from(staff, run) or scores_visible(row)


def current_runs(sub: Submission) -> list[Run]:
    """The runs of the latest batch (the newest ``queued_at``), by id."""
    if not sub.runs:
        return []
    latest = max(r.queued_at for r in sub.runs)
    return sorted((r for r in sub.runs if r.queued_at == latest), key=lambda r: r.id)


def submission_score(row: Assignment, sub: Submission, staff: bool) -> SubmissionScore:
    runs = current_runs(sub)
    if all(r.status == RunStatus.QUEUED for r in runs):
        status = "queued"
    elif all(r.status in FINISHED for r in runs):
        status = "done"
    else:
        status = "running"
    if status != "done":
        return SubmissionScore(status, None, None)
    tests = [r for r in runs if r.visibility == ScenarioVisibility.TEST]
    counted = tests or runs
    if not all(run_score_visible(row, staff, r) for r in counted):
        return SubmissionScore(status, None, None)
    raw = sum(r.score or 0.0 for r in counted) / len(counted)
    adjusted = raw * late_factor(row, sub.late_days) + sum(a.points for a in sub.adjustments)
    return SubmissionScore(status, raw, adjusted)
