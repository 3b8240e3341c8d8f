"""Who may open the staff pages: the course's instructors and TAs, and admins. To anyone
else — a student of the course, staff of another course, a user in no course — a staff page
does not exist (NotFound, the 404 page), exactly as for an id that is not there.

Editing an assignment and regrading a whole one is for its instructors and admins
(:func:`server.accounts.access.require_editor`): a TA sees those pages' forms disabled and
gets 403 when posting them anyway.
"""

from __future__ import annotations

from sqlalchemy.orm import Session as DbSession

from server.accounts.access import visible_submission
from server.accounts.assignments import visible_assignment
from server.accounts.courses import is_staff, visible_course
from server.db.models import Assignment, Course, CourseRole, Run, User
from server.errors import NotFound


def may_edit(user: User, role: CourseRole | None) -> bool:
    """Instructors of the course and admins edit assignments (TAs do not)."""
    return is_staff(user, role) and role != CourseRole.TA


def staff_course(db: DbSession, user: User, course_id: int) -> tuple[Course, CourseRole | None]:
    course, role = visible_course(db, user, course_id)
    if not is_staff(user, role):
        raise NotFound(f"no course page {course_id} for you")
    return course, role


def staff_assignment(db: DbSession, user: User, assignment_id: int
                     ) -> tuple[Assignment, CourseRole | None]:
    row, role = visible_assignment(db, user, assignment_id)
    if not is_staff(user, role):
        raise NotFound(f"no assignment {assignment_id}")
    return row, role


def staff_run(db: DbSession, user: User, run_id: int) -> tuple[Run, Assignment]:
    """A run of a course the user is staff of (a student's own run too: NotFound here)."""
    run = db.get(Run, run_id)
    try:
        if run is None:
            raise NotFound("")
        _, row, staff = visible_submission(db, user, run.submission_id)
        if not staff:
            raise NotFound("")
    except NotFound:
        raise NotFound(f"no run {run_id}") from None
    return run, row
