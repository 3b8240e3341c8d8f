"""The population of the authorization tests: two courses with every role, an admin, a user
in no course; each user with a password (``PASSWORD``) and a formation."""

from __future__ import annotations

from dataclasses import dataclass, field

from argon2 import PasswordHasher

from planner.formations.shapes import grid
from planner.io import formation_to_json_dict
from server.accounts.courses import create_course, enrol
from server.accounts.users import create_user
from server.db.engine import make_engine, make_session_factory, transaction
from server.db.migrate import upgrade
from server.db.models import CourseRole, Formation, UserRole

PASSWORD = "password-for-tests"
#: username -> (server role, {course code: course role})
PEOPLE: dict[str, tuple[UserRole, dict[str, CourseRole]]] = {
    "admin": (UserRole.ADMIN, {}),
    "instr_a": (UserRole.INSTRUCTOR, {"course-a": CourseRole.INSTRUCTOR}),
    "ta_a": (UserRole.STUDENT, {"course-a": CourseRole.TA}),
    "stu_a": (UserRole.STUDENT, {"course-a": CourseRole.STUDENT}),
    "stu_a2": (UserRole.STUDENT, {"course-a": CourseRole.STUDENT}),
    "instr_b": (UserRole.INSTRUCTOR, {"course-b": CourseRole.INSTRUCTOR}),
    "stu_b": (UserRole.STUDENT, {"course-b": CourseRole.STUDENT}),
    "loner": (UserRole.STUDENT, {}),
}


@dataclass
class World:
    """Ids of what was seeded: courses by code, formations by owner."""

    courses: dict[str, int] = field(default_factory=dict)
    formations: dict[str, int] = field(default_factory=dict)


def seed_world(database_url: str) -> World:
    engine = make_engine(database_url)
    upgrade(engine)
    hasher = PasswordHasher(time_cost=1, memory_cost=64, parallelism=1)
    world = World()
    data = formation_to_json_dict(grid(4, spacing_m=2.0, name="seed"))
    with transaction(make_session_factory(engine)) as db:
        courses = {code: create_course(db, code, code.upper()) for code in ("course-a",
                                                                             "course-b")}
        world.courses = {code: c.id for code, c in courses.items()}
        for name, (role, memberships) in PEOPLE.items():
            user = create_user(db, hasher, name, role=role, password=PASSWORD)
            for code, course_role in memberships.items():
                enrol(db, courses[code], user, course_role)
            row = Formation(owner_id=user.id, name=f"{name}'s", n_points=4, data=data)
            db.add(row)
            db.flush()
            world.formations[name] = row.id
    engine.dispose()
    return world
