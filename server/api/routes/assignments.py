"""Course assignments: ``GET|POST /courses/{id}/assignments``, ``GET|PATCH
/assignments/{id}``, ``GET /assignments/{id}/starter``.

Students see the released assignments of their courses (published, release date past), and
of each only the validation scenarios; staff see all and create and edit them (audit-logged).
An assignment a user may not see answers 404 as if it did not exist.
"""

from __future__ import annotations

from fastapi import APIRouter, status
from fastapi.responses import PlainTextResponse
from sqlalchemy import select

from server.accounts import audit
from server.accounts.access import require_editor
from server.accounts.assignments import (
    catalogue_entry,
    create_assignment,
    released,
    update_assignment,
    visible_assignment,
)
from server.accounts.courses import is_staff, visible_course
from server.accounts.extensions import due_for, recompute_late_days
from server.api.deps import CurrentUser, Db, ObjectId, Page, State
from server.api.paging import paginate
from server.api.schemas import (
    AssignmentCreateIn,
    AssignmentList,
    AssignmentOut,
    AssignmentPolicyIn,
    AssignmentSummary,
    ScenarioOut,
)
from server.api.state import ServerState
from server.db.models import Assignment
from server.errors import InvalidInput

router = APIRouter(tags=["assignments"])


@router.get("/courses/{course_id}/assignments", response_model=AssignmentList,
            responses={401: {}, 404: {}})
def get_assignments(course_id: ObjectId, user: CurrentUser, db: Db, page: Page,
                    state: State) -> AssignmentList:
    """The course's assignments by due date (students: the released ones); staff also get
    the loaded assignment folders they can add."""
    course, role = visible_course(db, user, course_id)
    staff = is_staff(user, role)
    where = [Assignment.course_id == course.id]
    if not staff:
        where.append(released())
    query = select(Assignment).where(*where).order_by(Assignment.due_at.is_(None),
                                                      Assignment.due_at, Assignment.id)
    return paginate(db, query, page, AssignmentSummary.model_validate, AssignmentList,
                    available=sorted(state.catalogue.assignments) if staff else None)


@router.post("/courses/{course_id}/assignments", response_model=AssignmentOut,
             status_code=status.HTTP_201_CREATED,
             responses={401: {}, 403: {}, 404: {}, 409: {}, 422: {}})
def post_assignment(course_id: ObjectId, body: AssignmentCreateIn, user: CurrentUser, db: Db,
                    state: State) -> AssignmentOut:
    """Add a loaded assignment folder to the course with its policies (instructors)."""
    course, role = visible_course(db, user, course_id)
    require_editor(user, role)
    loaded = catalogue_entry(state.catalogue, body.slug)
    row = create_assignment(db, course, loaded, **body.model_dump(exclude={"slug"}))
    audit.record(db, user, "assignment.create", target_type="assignment", target_id=row.id,
                 course_id=course.id, slug=row.slug)
    return assignment_out(state, row, staff=True)


@router.get("/assignments/{assignment_id}", response_model=AssignmentOut,
            responses={401: {}, 404: {}})
def get_assignment(assignment_id: ObjectId, user: CurrentUser, db: Db,
                   state: State) -> AssignmentOut:
    """The README, drone count, constraints, rubric and scenarios (students: validation;
    ``due_at`` their own, an extension's when they have one)."""
    row, role = visible_assignment(db, user, assignment_id)
    staff = is_staff(user, role)
    out = assignment_out(state, row, staff=staff)
    return out if staff else out.model_copy(update={"due_at": due_for(db, row, user.id)})


@router.patch("/assignments/{assignment_id}", response_model=AssignmentOut,
              responses={401: {}, 403: {}, 404: {}, 422: {}})
def patch_assignment(assignment_id: ObjectId, body: AssignmentPolicyIn, user: CurrentUser,
                     db: Db, state: State) -> AssignmentOut:
    """Change policies (instructors): only the fields sent change; ``null`` clears a date
    or the limit. A new due date recomputes the late flag and late days of every
    submission (each student's extension still holds for them); the penalty applies to
    scores as they are read, so the gradebook follows both."""
    row, role = visible_assignment(db, user, assignment_id)
    require_editor(user, role)
    changes = body.model_dump(exclude_unset=True)
    for name in ("title", "late_penalty_per_day", "late_penalty_cap", "published",
                 "scores_published", "score_policy"):
        if name in changes and changes[name] is None:
            raise InvalidInput(f"{name} cannot be null")
    changed = update_assignment(row, changes)
    if changed:
        relate = {"late_days_changed": recompute_late_days(db, row)} if "due_at" in changed \
            else {}
        audit.record(db, user, "assignment.update", target_type="assignment",
                     target_id=row.id, course_id=row.course_id, changed=changed, **relate)
    return assignment_out(state, row, staff=True)


@router.get("/assignments/{assignment_id}/starter", response_class=PlainTextResponse,
            responses={200: {"content": {"text/x-python": {}}}, 401: {}, 404: {}})
def get_starter(assignment_id: ObjectId, user: CurrentUser, db: Db,
                state: State) -> PlainTextResponse:
    """The starter script (``starter.py``) to begin from."""
    row, _ = visible_assignment(db, user, assignment_id)
    text = catalogue_entry(state.catalogue, row.slug).read("starter.py")
    return PlainTextResponse(text, media_type="text/x-python", headers={
        "Content-Disposition": f'attachment; filename="{row.slug}_starter.py"'})


def assignment_out(state: ServerState, row: Assignment, staff: bool) -> AssignmentOut:
    spec = row.spec
    loaded = state.catalogue.assignments.get(row.slug)
    readme = loaded.read("README.md") if loaded else ""
    scenarios = [ScenarioOut(**s) for s in spec["scenarios"]
                 if staff or s["kind"] == "validation"]
    return AssignmentOut(**AssignmentSummary.model_validate(row).model_dump(), readme=readme,
                         drones=spec["drones"], constraints=spec["constraints"],
                         rubric=spec["rubric"], scenarios=scenarios)

