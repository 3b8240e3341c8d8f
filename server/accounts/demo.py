"""Demo data for a first start of the embedded default: an instructor, two students and a
course holding every loaded assignment (published, no due date), with random passwords
returned once (the caller prints them).

Seeded only into an empty database (no users yet), so it happens once.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from argon2 import PasswordHasher
from sqlalchemy import func, select
from sqlalchemy.orm import Session as DbSession

from planner.atomic import write_atomic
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


#: The demo logins, kept in the data folder (owner-only) so a demo restarted later can say
#: where they are; deleting it changes nothing else.
LOGINS_FILE = "demo-logins.txt"


def format_logins(logins: list[DemoLogin], url: str) -> str:
    """The text printed at first start (and kept in :data:`LOGINS_FILE`)."""
    lines = [f"Showlab demo data created. Log in at {url} with "
             "('showlab admin reset-password NAME' sets a new password):"]
    lines += [f"  {x.role:<10} {x.username:<12} {x.password}" for x in logins]
    lines.append("Set SHOWLAB_DEMO=0 before the first start to begin without demo data.")
    return "\n".join(lines)


def save_logins(data_dir: Path, text: str) -> Path:
    """Keep the demo logins' ``text`` in ``data_dir/LOGINS_FILE``, readable by its owner only
    (written atomically); returns its path."""
    path = data_dir / LOGINS_FILE

    def write(tmp: Path) -> None:
        tmp.write_text(text + "\n", encoding="utf-8")
        os.chmod(tmp, 0o600)
    write_atomic(path, write)
    return path
