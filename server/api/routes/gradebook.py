"""``GET /courses/{id}/gradebook`` and ``/gradebook.csv`` (Canvas's import format, or
Moodle's with ``?format=moodle``): the score that counts per student and assignment
(each assignment's ``score_policy``, or ``?policy=best|latest`` for every column), staff
only."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Query
from fastapi.responses import Response
from sqlalchemy.orm import Session as DbSession

from server.accounts.courses import is_staff, visible_course
from server.accounts.gradebook import EXPORTS, Gradebook, Policy, build_gradebook
from server.api.deps import CurrentUser, Db, ObjectId
from server.api.schemas import GradebookColumn, GradebookOut, GradebookRow, GradeCell
from server.db.models import User
from server.errors import Forbidden

router = APIRouter(prefix="/courses", tags=["gradebook"])
PolicyQuery = Annotated[Policy | None, Query(
    description="which finished submission counts in every column (default: each "
                "assignment's score_policy)")]
FormatQuery = Annotated[Literal["canvas", "moodle"], Query(
    description="canvas: Canvas's gradebook import (with its Points Possible row); moodle: "
                "Moodle's CSV grade import (Username identifier column)")]


def _book(db: DbSession, user: User, course_id: int, policy: Policy | None
          ) -> tuple[Gradebook, str]:
    course, role = visible_course(db, user, course_id)
    if not is_staff(user, role):
        raise Forbidden("only the course's instructors and TAs see its gradebook")
    return build_gradebook(db, course, policy), course.code


@router.get("/{course_id}/gradebook", response_model=GradebookOut,
            responses={401: {}, 403: {}, 404: {}})
def get_gradebook(course_id: ObjectId, user: CurrentUser, db: Db,
                  policy: PolicyQuery = None) -> GradebookOut:
    """Per student, each assignment's counted score (after the late penalty and manual
    adjustments), or null without a finished submission."""
    book, _ = _book(db, user, course_id, policy)
    columns = [GradebookColumn(id=a.id, slug=a.slug, title=a.title, max_score=a.max_score,
                               score_policy=policy or a.score_policy) for a in book.assignments]
    rows = []
    for u, section in book.students:
        cells = {}
        for a in book.assignments:
            e = book.entries.get((u.id, a.id))
            cells[str(a.id)] = None if e is None else GradeCell(
                score=e.score, submission_id=e.submission_id, version=e.version,
                late_days=e.late_days)
        rows.append(GradebookRow(user_id=u.id, username=u.username,
                                 display_name=u.display_name, section=section, scores=cells))
    return GradebookOut(policy=policy, assignments=columns, students=rows)


@router.get("/{course_id}/gradebook.csv", response_class=Response,
            responses={200: {"content": {"text/csv": {}}}, 401: {}, 403: {}, 404: {}})
def get_gradebook_csv(course_id: ObjectId, user: CurrentUser, db: Db,
                      policy: PolicyQuery = None, format: FormatQuery = "canvas"  # noqa: A002
                      ) -> Response:
    """The gradebook as a Canvas (default) or Moodle grade import CSV."""
    book, code = _book(db, user, course_id, policy)
    return Response(EXPORTS[format](book), media_type="text/csv; charset=utf-8", headers={
        "Content-Disposition": f'attachment; filename="{code}-gradebook-{format}.csv"'})
