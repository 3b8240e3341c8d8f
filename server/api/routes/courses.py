"""``GET /courses`` (yours; all for an admin), ``GET /courses/{id}``, and
``GET /courses/{id}/members`` (instructors, TAs and admins). A course you are not in answers
404 as if it did not exist."""

from __future__ import annotations

from fastapi import APIRouter
from sqlalchemy import select

from server.accounts.courses import is_staff, visible_course
from server.api.deps import CurrentUser, Db, ObjectId, Page
from server.api.paging import paginate
from server.api.schemas import CourseOut, MemberOut
from server.api.schemas import Page as PageOut
from server.db.models import Course, CourseRole, Enrolment, User, UserRole
from server.errors import Forbidden

router = APIRouter(prefix="/courses", tags=["courses"])


@router.get("", response_model=PageOut[CourseOut], responses={401: {}})
def get_courses(user: CurrentUser, db: Db, page: Page) -> PageOut[CourseOut]:
    """The courses you are enrolled in with your role (an admin: every course)."""
    role = Enrolment.role
    if user.role == UserRole.ADMIN:
        query = select(Course, role).outerjoin(
            Enrolment, (Enrolment.course_id == Course.id) & (Enrolment.user_id == user.id))
    else:
        query = select(Course, role).join(Enrolment).where(Enrolment.user_id == user.id)
    return paginate(db, query.order_by(Course.code), page, lambda row: course_out(*row))


@router.get("/{course_id}", response_model=CourseOut, responses={401: {}, 404: {}})
def get_course(course_id: ObjectId, user: CurrentUser, db: Db) -> CourseOut:
    return course_out(*visible_course(db, user, course_id))


@router.get("/{course_id}/members", response_model=PageOut[MemberOut],
            responses={401: {}, 403: {}, 404: {}})
def get_members(course_id: ObjectId, user: CurrentUser, db: Db, page: Page) -> PageOut[MemberOut]:
    """Everyone in the course with role and section, by username (staff only)."""
    course, role = visible_course(db, user, course_id)
    if not is_staff(user, role):
        raise Forbidden("only the course's instructors and TAs see its members")
    query = (select(Enrolment, User).join(User).where(Enrolment.course_id == course.id)
             .order_by(User.username))
    return paginate(db, query, page, lambda row: member_out(*row))


def member_out(enrolment: Enrolment, user: User) -> MemberOut:
    return MemberOut(user_id=user.id, username=user.username, display_name=user.display_name,
                     role=enrolment.role.value, section=enrolment.section)


def course_out(course: Course, role: CourseRole | None) -> CourseOut:
    return CourseOut(id=course.id, code=course.code, title=course.title, term=course.term,
                     role=role.value if role else None)
