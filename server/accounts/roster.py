"""Reading a Canvas roster (the gradebook CSV export) into accounts and enrolments.

Canvas's export has the columns ``Student`` ("Last, First"), ``ID`` (Canvas user id),
``SIS User ID``, ``SIS Login ID`` and ``Section``, then one column per assignment; its second
row may be ``Points Possible`` (and ``Test Student`` rows appear when an instructor used the
student view). The SIS Login ID becomes the username; without one, the SIS User ID, then
the Canvas ID prefixed ``canvas-``.
"""

from __future__ import annotations

import csv
import io
import secrets
from dataclasses import dataclass

from argon2 import PasswordHasher
from sqlalchemy.orm import Session as DbSession

from server.accounts.courses import enrol
from server.accounts.users import create_user, find_user, normalize_username
from server.db.models import Course, CourseRole, UserRole
from server.errors import InvalidInput

REQUIRED_COLUMNS = ("Student", "ID")
SKIPPED_NAMES = frozenset({"points possible", "test student", "student, test"})
#: The longest value each column may have (what the accounts and enrolments store).
FIELD_LIMITS = {"Student": 200, "ID": 64, "SIS User ID": 64, "SIS Login ID": 128,
                "Section": 100}


@dataclass(frozen=True)
class RosterRow:
    """One student of a roster; ``line`` is the CSV line it came from."""

    line: int
    display_name: str
    username: str
    canvas_id: str
    sis_user_id: str
    sis_login_id: str
    section: str


def display_name(canvas_name: str) -> str:
    """"Last, First" -> "First Last" (other forms unchanged)."""
    last, sep, first = canvas_name.partition(",")
    return f"{first.strip()} {last.strip()}" if sep and first.strip() else canvas_name.strip()


def read_roster(text: str) -> tuple[list[RosterRow], list[tuple[int, str]]]:
    """The students of a Canvas CSV export and the problem of every bad row as (line,
    message): a value longer than :data:`FIELD_LIMITS`, no username to make, a username that
    does not fit
    :data:`server.accounts.users.USERNAME_PATTERN`, or one an earlier row already has.
    InvalidInput when the file itself is not a roster (a required column missing, NUL bytes,
    a field the CSV reader refuses)."""
    if "\x00" in text:
        raise InvalidInput("roster: the file contains NUL bytes, so it is not a CSV text file")
    try:
        return _read_rows(csv.DictReader(io.StringIO(text.lstrip("\ufeff"))))
    except csv.Error as exc:
        raise InvalidInput(f"roster: not readable as CSV ({exc})") from None


def _read_rows(reader: csv.DictReader) -> tuple[list[RosterRow], list[tuple[int, str]]]:
    header = [h.strip() for h in reader.fieldnames or []]
    missing = [c for c in REQUIRED_COLUMNS if c not in header]
    if missing:
        raise InvalidInput(f"roster: missing column(s) {', '.join(missing)} (a Canvas export "
                           "has Student, ID, SIS User ID, SIS Login ID, Section)")
    reader.fieldnames = header
    rows: list[RosterRow] = []
    problems: list[tuple[int, str]] = []
    seen: dict[str, int] = {}
    for rec in reader:
        line = reader.line_num
        get = {k: (v or "").strip() for k, v in rec.items() if k is not None}
        name = get.get("Student", "")
        if not name or name.lower() in SKIPPED_NAMES:
            continue
        canvas_id, sis_user, sis_login = get.get("ID", ""), get.get("SIS User ID", ""), \
            get.get("SIS Login ID", "")
        username = sis_login or sis_user or (f"canvas-{canvas_id}" if canvas_id else "")
        if not username:
            problems.append((line, f"{name!r} has no SIS Login ID, SIS User ID or ID to make "
                                   "a username from"))
            continue
        too_long = [f"{column} (at most {most} characters)" for column, most in
                    FIELD_LIMITS.items() if len(get.get(column, "")) > most]
        if too_long:
            problems.append((line, "too long: " + ", ".join(too_long)))
            continue
        try:
            norm = normalize_username(username)
        except InvalidInput as exc:
            problems.append((line, exc.message))
            continue
        if norm in seen:
            problems.append((line, f"username {norm!r} is already on line {seen[norm]}"))
            continue
        seen[norm] = line
        rows.append(RosterRow(line, display_name(name), username, canvas_id, sis_user,
                              sis_login, get.get("Section", "")))
    return rows, problems


def parse_roster(text: str) -> list[RosterRow]:
    """The students of a Canvas CSV export; InvalidInput naming the line of the first bad
    row (:func:`read_roster` lists them all)."""
    rows, problems = read_roster(text)
    if problems:
        line, message = problems[0]
        raise InvalidInput(f"roster line {line}: {message}")
    return rows


@dataclass(frozen=True)
class ImportedStudent:
    """What the import did for one roster row; ``password`` is set only for a new account
    made with a generated password."""

    username: str
    created_user: bool
    created_enrolment: bool
    password: str | None


def import_roster(db: DbSession, hasher: PasswordHasher, course: Course, rows: list[RosterRow],
                  *, make_passwords: bool) -> list[ImportedStudent]:
    """Create the missing accounts and enrol every row as a student of ``course`` (in the
    caller's transaction: one bad row leaves nothing imported). Existing accounts keep their
    password and get the Canvas identifiers; an existing staff enrolment is not demoted."""
    done: list[ImportedStudent] = []
    for row in rows:
        try:
            user = find_user(db, row.username)
            password = new_password() if (user is None and make_passwords) else None
            created = user is None
            if user is None:
                user = create_user(db, hasher, row.username, role=UserRole.STUDENT,
                                   password=password, display_name=row.display_name)
        except InvalidInput as exc:
            raise InvalidInput(f"roster line {row.line}: {exc.message}") from exc
        user.canvas_id = row.canvas_id or user.canvas_id
        user.sis_user_id = row.sis_user_id or user.sis_user_id
        user.sis_login_id = row.sis_login_id or user.sis_login_id
        current = next((e for e in user.enrolments if e.course_id == course.id), None)
        role = current.role if current is not None else CourseRole.STUDENT
        _, new_enrolment = enrol(db, course, user, role, row.section)
        done.append(ImportedStudent(user.username, created, new_enrolment, password))
    return done


def new_password() -> str:
    """A random initial password (16 URL-safe characters, 96 bits)."""
    return secrets.token_urlsafe(12)
