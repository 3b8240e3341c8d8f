"""``GET /me``: who the request is authenticated as, with their course memberships."""

from __future__ import annotations

from fastapi import APIRouter
from sqlalchemy import select
from sqlalchemy.orm import Session as DbSession

from server.api.deps import CurrentUser, Db
from server.api.schemas import MembershipOut, MeOut
from server.db.models import Course, Enrolment, User

router = APIRouter(tags=["me"])


def me_out(db: DbSession, user: User) -> MeOut:
    rows = db.execute(select(Course, Enrolment.role).join(Enrolment)
                      .where(Enrolment.user_id == user.id).order_by(Course.code)).all()
    return MeOut(id=user.id, username=user.username, display_name=user.display_name,
                 email=user.email, role=user.role.value,
                 courses=[MembershipOut(course_id=c.id, code=c.code, title=c.title,
                                        role=r.value) for c, r in rows])


@router.get("/me", response_model=MeOut, responses={401: {}})
def me(user: CurrentUser, db: Db) -> MeOut:
    return me_out(db, user)
