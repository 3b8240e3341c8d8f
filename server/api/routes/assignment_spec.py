"""``GET``, ``PUT`` and ``DELETE /assignments/{id}/spec``: a course's edit of its assignment's
spec (``server.assignments.overrides``), for the course's staff (changes: its instructors and
admins, as for the policies).

``PUT`` validates the whole spec as ``assignment.yaml`` is validated and stores nothing on a
problem (422 ``invalid_input``, ``detail`` one ``{"loc", "message"}`` per problem); ``DELETE``
goes back to the published YAML. New submissions grade with the spec saved; runs graded
before keep their scores until a regrade (``POST /assignments/{id}/regrade``).
"""

from __future__ import annotations

from fastapi import APIRouter
from sqlalchemy.orm import Session as DbSession

from server.accounts.access import require_editor
from server.accounts.assignments import visible_assignment
from server.accounts.courses import is_staff
from server.api.deps import CurrentUser, Db, ObjectId, State
from server.api.schemas import SpecIn, SpecOut
from server.assignments.overrides import reset_spec, save_spec, spec_status
from server.db.models import Assignment, CourseRole, User
from server.errors import NotFound

router = APIRouter(tags=["assignments"])
RESPONSES: dict = {401: {}, 403: {}, 404: {}, 422: {}}


def spec_out(db: DbSession, row: Assignment) -> SpecOut:
    status = spec_status(db, row)
    return SpecOut(assignment_id=row.id, source="course" if status.edited else "folder",
                   spec=row.spec, sha256=row.spec_sha256, max_score=row.max_score,
                   saved_at=status.saved_at, saved_by=status.saved_by,
                   graded_submissions=status.submissions)


def staff_row(db: DbSession, user: User, assignment_id: int
              ) -> tuple[Assignment, CourseRole | None]:
    """The assignment for its course's staff; NotFound for anyone else (students read the
    constraints through ``GET /assignments/{id}``)."""
    row, role = visible_assignment(db, user, assignment_id)
    if not is_staff(user, role):
        raise NotFound(f"no assignment {assignment_id}")
    return row, role


@router.get("/assignments/{assignment_id}/spec", response_model=SpecOut,
            responses={401: {}, 404: {}})
def get_spec(assignment_id: ObjectId, user: CurrentUser, db: Db) -> SpecOut:
    """The spec the course grades new submissions with, and where it comes from."""
    row, _ = staff_row(db, user, assignment_id)
    return spec_out(db, row)


@router.put("/assignments/{assignment_id}/spec", response_model=SpecOut, responses=RESPONSES)
def put_spec(assignment_id: ObjectId, body: SpecIn, user: CurrentUser, db: Db,
             state: State) -> SpecOut:
    """Edit the spec for this course (instructors): the whole spec, validated as the YAML."""
    row, role = staff_row(db, user, assignment_id)
    require_editor(user, role)
    save_spec(db, state.catalogue, row, body.spec, user)
    return spec_out(db, row)


@router.delete("/assignments/{assignment_id}/spec", response_model=SpecOut,
               responses=RESPONSES)
def delete_spec(assignment_id: ObjectId, user: CurrentUser, db: Db, state: State) -> SpecOut:
    """Back to the published ``assignment.yaml`` (instructors)."""
    row, role = staff_row(db, user, assignment_id)
    require_editor(user, role)
    reset_spec(db, state.catalogue, row, user)
    return spec_out(db, row)
