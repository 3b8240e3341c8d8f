"""Who may do what with a course's submissions and assignments: the access rules the routes
apply (they raise the domain errors of ``server.errors``; ``server.api.errors`` makes them
HTTP answers). Someone who may not see a thing gets NotFound, as if it did not exist;
someone who may see it but not change it gets Forbidden."""

from __future__ import annotations

from sqlalchemy.orm import Session as DbSession

from server.accounts.courses import course_role, is_staff, visible_course
from server.db.models import Assignment, CourseRole, Run, Submission, User
from server.errors import Forbidden, NotFound


def visible_submission(db: DbSession, user: User, submission_id: int
                       ) -> tuple[Submission, Assignment, bool]:
    """The submission, its assignment and whether the user is staff there; NotFound unless
    it is the user's own or the user is staff of its course."""
    sub = db.get(Submission, submission_id)
    row = db.get(Assignment, sub.assignment_id) if sub else None
    if sub is None or row is None:
        raise NotFound(f"no submission {submission_id}")
    if sub.user_id == user.id:
        return sub, row, is_staff(user, course_role(db, user, row.course_id))
    try:
        _, role = visible_course(db, user, row.course_id)
    except NotFound:
        raise NotFound(f"no submission {submission_id}") from None
    if not is_staff(user, role):
        raise NotFound(f"no submission {submission_id}")
    return sub, row, True


def visible_run(db: DbSession, user: User, run_id: int) -> tuple[Run, Assignment, bool]:
    """The run, its assignment and whether the user is staff there; NotFound (naming the run)
    under the rule of :func:`visible_submission`."""
    run = db.get(Run, run_id)
    if run is None:
        raise NotFound(f"no run {run_id}")
    try:
        _, row, staff = visible_submission(db, user, run.submission_id)
    except NotFound:
        raise NotFound(f"no run {run_id}") from None
    return run, row, staff


def require_editor(user: User, role: CourseRole | None) -> None:
    """Instructors of the course (``role``: the user's role in it) and admins create and edit
    its assignments; a TA or student gets Forbidden."""
    if not is_staff(user, role) or role == CourseRole.TA:
        raise Forbidden("only the course's instructors create and edit assignments")
