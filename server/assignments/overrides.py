"""A course's edit of its assignment's spec: the formations, constraints, scenarios and rubric
of ``assignment.yaml`` changed for one course, in the database (``spec_overrides``).

Invariants:

- ``Assignment.spec`` / ``spec_sha256`` / ``max_score`` are the spec the course grades new
  submissions with (``queue_runs`` stamps runs with that SHA): the folder's
  (:func:`server.accounts.assignments.spec_document`) or an edit.
- The spec is an *edit* while a :class:`SpecOverride` of the assignment has its SHA-256
  (:func:`active_override`). Saving a spec equal to the folder's is a reset: no edit.
- An edit is validated exactly as the YAML is: the pydantic model
  :class:`server.grading.assignment.Assignment`, then its ``problems`` against the folder
  (formation files, the simulator's settings, the rubric's names). On any problem nothing
  is stored (:class:`SpecProblems` lists each with its location).
- Every edit saved is kept: a run queued with it grades with it (:func:`edited_assignment`,
  what the run queue calls), also after a later edit or a reset. Runs graded before keep
  their scores until a regrade; an assignment regrade re-reads the folder only into the
  courses without an edit (``server.accounts.regrade.reload_spec``).
- Every save and reset is audit-logged (``assignment.spec`` / ``assignment.spec_reset``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from datetime import datetime
from functools import lru_cache
from pathlib import Path
from typing import Any

from pydantic import ValidationError
from sqlalchemy import func, select
from sqlalchemy.orm import Session as DbSession

from server.accounts import audit
from server.accounts.assignments import catalogue_entry, spec_digest, spec_document
from server.db.base import utcnow
from server.db.models import Assignment, SpecOverride, Submission, SubmissionKind, User
from server.errors import InvalidInput
from server.grading.assignment import Assignment as AssignmentSpec
from server.grading.loader import Catalogue, LoadedAssignment, error_message
from server.grading.namespace import known_field


class SpecProblems(InvalidInput):
    """An edited spec that does not validate: ``problems`` is ``[(location, message)]``, the
    location a tuple as pydantic gives it (``("rubric", 2, "weight")``); ``detail`` lists them
    as JSON."""

    def __init__(self, problems: list[tuple[tuple, str]]) -> None:
        self.problems = problems
        super().__init__(f"the spec does not validate ({len(problems)} problem"
                         f"{'s' if len(problems) != 1 else ''}); nothing was saved",
                         [{"loc": list(loc), "message": msg} for loc, msg in problems])


def check_spec(doc: dict[str, Any], folder: Path) -> AssignmentSpec:
    """``doc`` validated as ``assignment.yaml`` is (formation files read from ``folder``);
    :class:`SpecProblems` with every problem."""
    try:
        spec = AssignmentSpec.model_validate(doc)
    except ValidationError as exc:
        raise SpecProblems([(tuple(e["loc"]), error_message(e)) for e in exc.errors()]) \
            from None
    problems = spec.problems(folder, known_field)
    if problems:
        raise SpecProblems(problems)
    return spec


def active_override(db: DbSession, row: Assignment) -> SpecOverride | None:
    """The edit ``row`` grades with now, or None when it grades with its folder's spec."""
    return db.scalar(select(SpecOverride).where(SpecOverride.assignment_id == row.id,
                                                SpecOverride.sha256 == row.spec_sha256))


@dataclass(frozen=True)
class SpecStatus:
    """Where a course's spec comes from: ``edited`` (an edit, saved at ``saved_at`` by
    ``saved_by``) or the folder's YAML; ``submissions``: graded submissions of the
    assignment (their runs keep their scores until a regrade when the spec changes)."""

    edited: bool
    saved_at: datetime | None
    saved_by: str | None
    submissions: int


def spec_status(db: DbSession, row: Assignment) -> SpecStatus:
    edit = active_override(db, row)
    author = db.get(User, edit.saved_by_id) if edit and edit.saved_by_id else None
    count = db.scalar(select(func.count()).select_from(Submission).where(
        Submission.assignment_id == row.id, Submission.kind == SubmissionKind.GRADED)) or 0
    return SpecStatus(edit is not None, edit.saved_at if edit else None,
                      author.username if author else None, count)


def save_spec(db: DbSession, catalogue: Catalogue, row: Assignment, doc: dict[str, Any],
              actor: User) -> bool:
    """Make ``doc`` (a spec document, as ``row.spec``) the spec ``row`` grades new
    submissions with; returns whether it changed. :class:`SpecProblems` (nothing stored)
    when it does not validate; InvalidInput when the folder is not loaded."""
    loaded = catalogue_entry(catalogue, row.slug)
    spec = check_spec(doc, loaded.folder)
    canonical = spec.model_dump(mode="json")
    sha = spec_digest(canonical)
    if sha == row.spec_sha256:
        return False
    if sha != spec_document(loaded)[1]:
        kept = db.scalar(select(SpecOverride).where(SpecOverride.assignment_id == row.id,
                                                    SpecOverride.sha256 == sha))
        if kept is None:
            kept = SpecOverride(assignment_id=row.id, sha256=sha, spec=canonical)
            db.add(kept)
        kept.saved_by_id, kept.saved_at = actor.id, utcnow()
    changed = sorted(k for k in canonical if canonical[k] != row.spec.get(k))
    _apply(row, canonical, sha, spec.max_points)
    audit.record(db, actor, "assignment.spec", target_type="assignment", target_id=row.id,
                 course_id=row.course_id, changed=changed, sha256=sha,
                 edited=sha != spec_document(loaded)[1])
    return True


def reset_spec(db: DbSession, catalogue: Catalogue, row: Assignment, actor: User) -> bool:
    """Grade ``row`` with its folder's spec again (the edits stay kept for the runs queued
    with them); returns whether it changed."""
    loaded = catalogue_entry(catalogue, row.slug)
    doc, sha = spec_document(loaded)
    if sha == row.spec_sha256:
        return False
    _apply(row, doc, sha, loaded.spec.max_points)
    audit.record(db, actor, "assignment.spec_reset", target_type="assignment",
                 target_id=row.id, course_id=row.course_id, sha256=sha)
    return True


def _apply(row: Assignment, doc: dict[str, Any], sha: str, max_points: float) -> None:
    row.spec, row.spec_sha256, row.max_score = doc, sha, max_points


def course_assignment(catalogue: Catalogue, row: Assignment) -> LoadedAssignment | None:
    """``row``'s folder with the spec the course grades with (its edit, if any), or None
    when the folder is not loaded: what the course's previews draw."""
    return _with_spec(catalogue, row.slug, row.spec)


def edited_assignment(db: DbSession, catalogue: Catalogue, assignment_id: int,
                      slug: str, sha: str | None) -> LoadedAssignment | None:
    """What a run queued with spec ``sha`` of assignment ``assignment_id`` grades with when
    that spec is one of the course's edits (the folder with the edited spec); None when it
    is not an edit (the folder's own spec: ``server.grading.queue.current_assignment``) or
    the folder is not loaded. The run queue calls this for every run it grades."""
    if sha is None:
        return None
    doc = db.scalar(select(SpecOverride.spec).where(SpecOverride.assignment_id == assignment_id,
                                                    SpecOverride.sha256 == sha))
    return None if doc is None else _with_spec(catalogue, slug, doc)


def _with_spec(catalogue: Catalogue, slug: str, doc: dict[str, Any]) -> LoadedAssignment | None:
    loaded = catalogue.assignments.get(slug)
    if loaded is None:
        return None
    return _built(slug, loaded.folder, json.dumps(doc, sort_keys=True))


@lru_cache(maxsize=64)
def _built(slug: str, folder: Path, doc_json: str) -> LoadedAssignment:
    """One :class:`LoadedAssignment` per spec document (its formations built once, as the
    catalogue's are, and shared read-only by the runs graded with it)."""
    return LoadedAssignment(slug, folder, AssignmentSpec.model_validate_json(doc_json))
