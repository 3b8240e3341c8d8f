"""``GET|POST /assignments/{id}/extensions`` and ``DELETE /assignments/{id}/extensions/{ext}``:
a later due date for one student, by the course's staff (audit-logged). The student's late
flag and penalty count from it (``server.accounts.extensions``). Students who see the
assignment get 403; anyone outside the course 404."""

from __future__ import annotations

from fastapi import APIRouter, Response, status

from server.accounts import audit
from server.accounts.assignments import visible_assignment
from server.accounts.courses import is_staff
from server.accounts.extensions import course_student, extensions_of, grant, withdraw
from server.api.deps import CurrentUser, Db, ObjectId
from server.api.schemas import ExtensionIn, ExtensionOut
from server.db.models import Assignment, Extension, User
from server.errors import Forbidden

router = APIRouter(prefix="/assignments", tags=["grading"])


def _staff_assignment(db, user: User, assignment_id: int) -> Assignment:
    row, role = visible_assignment(db, user, assignment_id)
    if not is_staff(user, role):
        raise Forbidden("only the course's instructors and TAs manage extensions")
    return row


def _out(ext: Extension, student: User) -> ExtensionOut:
    return ExtensionOut(id=ext.id, assignment_id=ext.assignment_id, user_id=ext.user_id,
                        username=student.username, due_at=ext.due_at,
                        granted_by_id=ext.granted_by_id, created_at=ext.created_at)


@router.get("/{assignment_id}/extensions", response_model=list[ExtensionOut],
            responses={401: {}, 403: {}, 404: {}})
def get_extensions(assignment_id: ObjectId, user: CurrentUser, db: Db) -> list[ExtensionOut]:
    """The assignment's extensions, by username."""
    row = _staff_assignment(db, user, assignment_id)
    return [_out(e, u) for e, u in extensions_of(db, row)]


@router.post("/{assignment_id}/extensions", response_model=ExtensionOut,
             status_code=status.HTTP_201_CREATED, responses={401: {}, 403: {}, 404: {}, 422: {}})
def post_extension(assignment_id: ObjectId, body: ExtensionIn, user: CurrentUser,
                   db: Db) -> ExtensionOut:
    """Give a student their own due date (replaces an earlier extension of theirs); their
    submissions' late days are recomputed."""
    row = _staff_assignment(db, user, assignment_id)
    student = course_student(db, row, body.user)
    ext = grant(db, row, student, body.due_at, user)
    audit.record(db, user, "extension.grant", target_type="extension", target_id=ext.id,
                 course_id=row.course_id, assignment_id=row.id, user_id=student.id,
                 due_at=ext.due_at.isoformat())
    return _out(ext, student)


@router.delete("/{assignment_id}/extensions/{extension_id}",
               status_code=status.HTTP_204_NO_CONTENT, response_class=Response,
               responses={401: {}, 403: {}, 404: {}})
def delete_extension(assignment_id: ObjectId, extension_id: ObjectId, user: CurrentUser,
                     db: Db) -> Response:
    """Withdraw an extension: the assignment's due date holds for the student again."""
    row = _staff_assignment(db, user, assignment_id)
    ext = withdraw(db, row, extension_id)
    audit.record(db, user, "extension.withdraw", target_type="extension", target_id=ext.id,
                 course_id=row.course_id, assignment_id=row.id, user_id=ext.user_id)
    return Response(status_code=status.HTTP_204_NO_CONTENT)
