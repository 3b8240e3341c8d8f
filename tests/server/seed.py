"""The population of the authorization tests: two courses with every role, an admin, a user
in no course; each user with a password (``PASSWORD``) and a formation. Each course has the
published ``crossing_swap`` (quick: kinematic, two scenarios) and an unpublished
``lit_shape``; each course's first student has one submission of ``crossing_swap`` (the
starter), its runs queued.

A ``tag`` seeds a second, independent population into a database that has one: every
username and course code ends in the tag (``World.username`` names a tagged user), so tests
sharing one server can each have people and courses of their own."""

from __future__ import annotations

from dataclasses import dataclass, field

from argon2 import PasswordHasher
from sqlalchemy import select

from planner.formations.shapes import grid
from planner.io import formation_to_json_dict
from server.accounts.assignments import create_assignment
from server.accounts.courses import create_course, enrol
from server.accounts.submissions import create_submission
from server.accounts.users import create_user
from server.db.engine import make_engine, make_session_factory, transaction
from server.db.migrate import upgrade
from server.db.models import Assignment, CourseRole, Formation, User, UserRole
from server.grading.loader import load_assignments
from server.settings import REPO_ASSIGNMENTS

PASSWORD = "password-for-tests"
#: The quick assignment the grading tests submit to, and one left unpublished.
QUICK, UNPUBLISHED = "crossing_swap", "lit_shape"
#: Who has a submission of QUICK in the seed (one per course).
SUBMITTERS = ("stu_a", "stu_b")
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
    """Ids of what was seeded: courses by code, formations by owner, assignments by
    (course code, slug), submissions and their runs by submitter."""

    courses: dict[str, int] = field(default_factory=dict)
    formations: dict[str, int] = field(default_factory=dict)
    assignments: dict[tuple[str, str], int] = field(default_factory=dict)
    submissions: dict[str, int] = field(default_factory=dict)
    runs: dict[str, list[int]] = field(default_factory=dict)
    #: What the seeded usernames and course codes end in ("" for the plain population).
    tag: str = ""

    def username(self, name: str) -> str:
        """The seeded username of PEOPLE's ``name`` (``name`` plus the tag)."""
        return f"{name}{self.tag}"


def seed_world(database_url: str, tag: str = "",
               submitters: tuple[str, ...] = SUBMITTERS) -> World:
    """Seed PEOPLE, the courses and their assignments (names ending in ``tag``), and one
    starter submission of QUICK by each of ``submitters``; the ids come back by plain
    (untagged) name."""
    engine = make_engine(database_url)
    upgrade(engine)
    hasher = PasswordHasher(time_cost=1, memory_cost=64, parallelism=1)
    world = World(tag=tag)
    data = formation_to_json_dict(grid(4, spacing_m=2.0, name="seed"))
    with transaction(make_session_factory(engine)) as db:
        courses = {code: create_course(db, f"{code}{tag}", code.upper())
                   for code in ("course-a", "course-b")}
        world.courses = {code: c.id for code, c in courses.items()}
        for name, (role, memberships) in PEOPLE.items():
            user = create_user(db, hasher, world.username(name), role=role, password=PASSWORD)
            for code, course_role in memberships.items():
                enrol(db, courses[code], user, course_role)
            row = Formation(owner_id=user.id, name=f"{name}'s", n_points=4, data=data)
            db.add(row)
            db.flush()
            world.formations[name] = row.id
        catalogue = load_assignments(REPO_ASSIGNMENTS)
        for code, course in courses.items():
            for slug, published in ((QUICK, True), (UNPUBLISHED, False)):
                a = create_assignment(db, course, catalogue.assignments[slug],
                                      published=published)
                world.assignments[code, slug] = a.id
        for name in submitters:
            user = db.scalar(select(User).where(User.username == world.username(name)))
            code = next(iter(PEOPLE[name][1]))
            a = db.get(Assignment, world.assignments[code, QUICK])
            sub = create_submission(db, a, user, catalogue.assignments[QUICK].read("starter.py"))
            world.submissions[name] = sub.id
            world.runs[name] = [r.id for r in sub.runs]
    engine.dispose()
    return world
