"""Demo data for a first start of the embedded default: an instructor, two students and a
course holding every loaded assignment (published, no due date), with random passwords
returned once (the caller prints them).

Seeded only into an empty database (no users yet), so it happens once.
"""

from __future__ import annotations

from dataclasses import dataclass

from argon2 import PasswordHasher
from sqlalchemy import func, select
from sqlalchemy.orm import Session as DbSession

from server.accounts import audit
from server.accounts.assignments import create_assignment
from server.accounts.courses import create_course, enrol
from server.accounts.roster import new_password
from server.accounts.users import create_user
from server.db.models import CourseRole, User, UserRole
from server.grading.loader import Catalogue

DEMO_COURSE = "demo"
#: (username, server role, course role, display name)
DEMO_USERS = (("instructor", UserRole.INSTRUCTOR, CourseRole.INSTRUCTOR, "Demo Instructor"),
              ("alice", UserRole.STUDENT, CourseRole.STUDENT, "Alice Student"),
              ("bob", UserRole.STUDENT, CourseRole.STUDENT, "Bob Student"))


@dataclass(frozen=True)
class DemoLogin:
    username: str
    password: str
    role: str


def seed_demo(db: DbSession, hasher: PasswordHasher,
              catalogue: Catalogue | None = None) -> list[DemoLogin]:
    """Create the demo course and logins in an empty database and return the logins; return
    [] (and change nothing) when the database already has users."""
    if db.scalar(select(func.count()).select_from(User)):
        return []
    course = create_course(db, DEMO_COURSE, "Showlab demo course", "demo")
    logins = []
    for username, role, course_role, name in DEMO_USERS:
        password = new_password()
        user = create_user(db, hasher, username, role=role, password=password,
                           display_name=name)
        enrol(db, course, user, course_role)
        logins.append(DemoLogin(username, password, course_role.value))
    for loaded in (catalogue.assignments.values() if catalogue else ()):
        create_assignment(db, course, loaded, published=True)
    audit.record(db, None, "demo.seed", target_type="course", target_id=course.id,
                 course_id=course.id)
    return logins


def format_logins(logins: list[DemoLogin], url: str) -> str:
    """The text printed once at first start."""
    lines = [f"Showlab demo data created. Log in at {url} with (shown only now; "
             "'showlab admin reset-password NAME' sets a new one):"]
    lines += [f"  {x.role:<10} {x.username:<12} {x.password}" for x in logins]
    lines.append("Set SHOWLAB_DEMO=0 before the first start to begin without demo data.")
    return "\n".join(lines)
