"""``GET /courses`` (yours; all for an admin), ``GET /courses/{id}``, and
``GET /courses/{id}/members`` (instructors, TAs and admins). A course you are not in answers
404 as if it did not exist."""

from __future__ import annotations

from fastapi import APIRouter
from sqlalchemy import func, select

from server.accounts.courses import is_staff, visible_course
from server.api.deps import CurrentUser, Db, ObjectId, Page
from server.api.schemas import CourseOut, MemberOut
from server.api.schemas import Page as PageOut
from server.db.models import Course, Enrolment, User, UserRole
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
    total = db.scalar(select(func.count()).select_from(query.subquery())) or 0
    rows = db.execute(query.order_by(Course.code).offset(page.offset).limit(page.limit)).all()
    items = [CourseOut(id=c.id, code=c.code, title=c.title, term=c.term,
                       role=r.value if r else None) for c, r in rows]
    return PageOut[CourseOut](items=items, total=total, offset=page.offset, limit=page.limit)


@router.get("/{course_id}", response_model=CourseOut, responses={401: {}, 404: {}})
def get_course(course_id: ObjectId, user: CurrentUser, db: Db) -> CourseOut:
    course, role = visible_course(db, user, course_id)
    return CourseOut(id=course.id, code=course.code, title=course.title, term=course.term,
                     role=role.value if role else None)


@router.get("/{course_id}/members", response_model=PageOut[MemberOut],
            responses={401: {}, 403: {}, 404: {}})
def get_members(course_id: ObjectId, user: CurrentUser, db: Db, page: Page) -> PageOut[MemberOut]:
    """Everyone in the course with role and section, by username (staff only)."""
    course, role = visible_course(db, user, course_id)
    if not is_staff(user, role):
        raise Forbidden("only the course's instructors and TAs see its members")
    where = Enrolment.course_id == course.id
    total = db.scalar(select(func.count()).select_from(Enrolment).where(where)) or 0
    rows = db.execute(select(Enrolment, User).join(User).where(where).order_by(User.username)
                      .offset(page.offset).limit(page.limit)).all()
    items = [MemberOut(user_id=u.id, username=u.username, display_name=u.display_name,
                       role=e.role.value, section=e.section) for e, u in rows]
    return PageOut[MemberOut](items=items, total=total, offset=page.offset, limit=page.limit)
