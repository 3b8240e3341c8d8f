"""``showlab admin ACTION ...``: accounts and courses, on the server machine.

  create-user NAME --role student|instructor|admin [--password-stdin]
  create-course CODE [--title TITLE] [--term TERM]
  enrol COURSE USER --role student|ta|instructor [--section SECTION]
  import-roster COURSE ROSTER.csv [--credentials FILE]
  reset-password NAME [--password-stdin]
  add-assignment COURSE SLUG [--due WHEN] [--release WHEN] [--late-penalty-per-day F]
                 [--late-penalty-cap F] [--limit N] [--period-s S] [--draft] [--publish-scores]

Works on the database the server uses (SHOWLAB_DATA_DIR, SHOWLAB_DATABASE_URL) and brings it
to the newest schema first. Without --password-stdin a random password is made and printed
once. Every action is one transaction (a bad roster row imports nothing) and is written to
the audit log. Exit status 0 on success, 2 for bad input (named on stderr).
"""

from __future__ import annotations

import argparse
import csv
import io
import os
import sys
from datetime import UTC, datetime
from pathlib import Path

EXIT_BAD_INPUT = 2


def register(p: argparse.ArgumentParser) -> None:
    actions = p.add_subparsers(dest="action", metavar="ACTION", required=True)

    a = actions.add_parser("create-user", help="add a user", description="Add a user.")
    a.add_argument("name", metavar="NAME", help="username (stored lower case)")
    a.add_argument("--role", choices=["student", "instructor", "admin"], required=True,
                   help="role on the server (course roles come with 'enrol')")
    a.add_argument("--display-name", default="", help="name shown to others")
    a.add_argument("--email", default=None)
    _password_option(a)
    a.set_defaults(func=create_user)

    a = actions.add_parser("create-course", help="add a course", description="Add a course.")
    a.add_argument("code", metavar="CODE", help="short unique name, e.g. ae4320-2026")
    a.add_argument("--title", default="")
    a.add_argument("--term", default="")
    a.set_defaults(func=create_course)

    a = actions.add_parser("enrol", help="put a user in a course with a role",
                           description="Put a user in a course (or change their role).")
    a.add_argument("course", metavar="COURSE", help="course code")
    a.add_argument("user", metavar="USER", help="username")
    a.add_argument("--role", choices=["student", "ta", "instructor"], required=True)
    a.add_argument("--section", default="")
    a.set_defaults(func=enrol)

    a = actions.add_parser("import-roster", help="enrol the students of a Canvas CSV export",
                           description="Enrol the students of a Canvas gradebook CSV export "
                           "(columns Student, ID, SIS User ID, SIS Login ID, Section).")
    a.add_argument("course", metavar="COURSE", help="course code")
    a.add_argument("roster", metavar="ROSTER.csv", type=Path)
    a.add_argument("--credentials", type=Path, default=None, metavar="FILE",
                   help="give new accounts random passwords and write them to this CSV "
                   "(mode 0600); without it new accounts get none until reset-password")
    a.set_defaults(func=import_roster)

    a = actions.add_parser("reset-password", help="set a user's password (ends their sessions)",
                           description="Set a new password and end the user's sessions.")
    a.add_argument("name", metavar="NAME")
    _password_option(a)
    a.set_defaults(func=reset_password)

    a = actions.add_parser(
        "add-assignment", help="add an assignment folder to a course",
        description="Add an assignment folder of SHOWLAB_ASSIGNMENTS_DIR (default the "
        "repository's assignments/) to a course, with its policies. Times are ISO 8601 "
        "(2027-03-01T23:59); without a zone they are UTC.")
    a.add_argument("course", metavar="COURSE", help="course code")
    a.add_argument("slug", metavar="SLUG", help="the assignment folder's name")
    a.add_argument("--due", type=_when, default=None, metavar="WHEN", help="due date")
    a.add_argument("--release", type=_when, default=None, metavar="WHEN",
                   help="students see it from then (default: at once)")
    a.add_argument("--late-penalty-per-day", type=float, default=None, metavar="F",
                   help="fraction of the score lost per day late (0.1 = 10 %%; default 0)")
    a.add_argument("--late-penalty-cap", type=float, default=None, metavar="F",
                   help="largest late penalty (fraction; default 1)")
    a.add_argument("--limit", type=int, default=None, metavar="N",
                   help="submissions allowed per student (default: no limit)")
    a.add_argument("--period-s", type=int, default=None, metavar="S",
                   help="the limit counts per S seconds (default: the whole assignment)")
    a.add_argument("--draft", action="store_true", help="do not publish it to students yet")
    a.add_argument("--publish-scores", action="store_true",
                   help="students see hidden-test scores after the due date")
    a.set_defaults(func=add_assignment)


def _when(text: str) -> datetime:
    """An ISO 8601 time; a time without a zone is UTC."""
    try:
        value = datetime.fromisoformat(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an ISO 8601 time such as "
                                         "2027-03-01T23:59") from None
    return value if value.tzinfo else value.replace(tzinfo=UTC)


def _password_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--password-stdin", action="store_true",
                        help="read the password from the first line of stdin "
                        "(else a random one is made and printed)")


def _password(args: argparse.Namespace) -> tuple[str, bool]:
    """The password to set and whether it was generated (then it is printed)."""
    from server.accounts.roster import new_password

    if args.password_stdin:
        return sys.stdin.readline().rstrip("\r\n"), False
    return new_password(), True


def _run(args: argparse.Namespace, action) -> int:
    """Open the database (upgraded), run ``action(db, hasher)`` in one transaction, and turn
    a domain error into one line on stderr."""
    from server.accounts.passwords import make_hasher
    from server.db.engine import make_engine, make_session_factory, transaction
    from server.db.migrate import upgrade
    from server.errors import ShowlabError
    from server.settings import Settings

    settings = Settings()
    try:
        engine = make_engine(settings.database)
        upgrade(engine)
        with transaction(make_session_factory(engine)) as db:
            lines = action(db, make_hasher(settings))
    except (ShowlabError, OSError) as exc:
        print(f"showlab admin {args.action}: {getattr(exc, 'message', exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    for line in lines:
        print(line)
    return 0


def create_user(args: argparse.Namespace) -> int:
    from server.accounts import audit, users
    from server.db.models import UserRole

    password, generated = _password(args)

    def action(db, hasher):
        user = users.create_user(db, hasher, args.name, role=UserRole(args.role),
                                 password=password, display_name=args.display_name,
                                 email=args.email)
        audit.record(db, None, "user.create", target_type="user", target_id=user.id,
                     role=args.role)
        out = [f"created {args.role} {user.username} (id {user.id})"]
        return out + ([f"password: {password}"] if generated else [])

    return _run(args, action)


def create_course(args: argparse.Namespace) -> int:
    from server.accounts import audit, courses

    def action(db, _hasher):
        course = courses.create_course(db, args.code, args.title, args.term)
        audit.record(db, None, "course.create", target_type="course", target_id=course.id,
                     course_id=course.id)
        return [f"created course {course.code} (id {course.id})"]

    return _run(args, action)


def enrol(args: argparse.Namespace) -> int:
    from server.accounts import audit, courses, users
    from server.db.models import CourseRole

    def action(db, _hasher):
        course = courses.find_course(db, args.course)
        user = users.get_user(db, args.user)
        row, created = courses.enrol(db, course, user, CourseRole(args.role), args.section)
        audit.record(db, None, "enrolment.set", target_type="enrolment", target_id=row.id,
                     course_id=course.id, user=user.username, role=args.role)
        verb = "enrolled" if created else "updated"
        return [f"{verb} {user.username} in {course.code} as {args.role}"]

    return _run(args, action)


def import_roster(args: argparse.Namespace) -> int:
    from server.accounts import audit, courses, roster

    def action(db, hasher):
        course = courses.find_course(db, args.course)
        rows = roster.parse_roster(args.roster.read_text(encoding="utf-8-sig"))
        done = roster.import_roster(db, hasher, course, rows,
                                    make_passwords=args.credentials is not None)
        if args.credentials is not None:
            _write_credentials(args.credentials, [(d.username, d.password) for d in done
                                                  if d.password])
        audit.record(db, None, "roster.import", target_type="course", target_id=course.id,
                     course_id=course.id, students=len(done),
                     new_accounts=sum(d.created_user for d in done))
        new = sum(d.created_user for d in done)
        enrolled = sum(d.created_enrolment for d in done)
        out = [f"{course.code}: {len(done)} students in the roster, {new} new accounts, "
               f"{enrolled} new enrolments"]
        if new and args.credentials is None:
            out.append("new accounts have no password yet: give each one with "
                       "'showlab admin reset-password NAME' (or import with --credentials)")
        elif args.credentials is not None:
            out.append(f"initial passwords written to {args.credentials}")
        return out

    return _run(args, action)


def _write_credentials(path: Path, pairs: list[tuple[str, str | None]]) -> None:
    """The new accounts' initial passwords as CSV (username,password), owner-only, atomic."""
    from planner.atomic import write_atomic

    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(["username", "password"])
    writer.writerows(pairs)

    def write(tmp: Path) -> None:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        with os.fdopen(fd, "w", newline="") as f:
            f.write(buf.getvalue())

    write_atomic(path, write)


def reset_password(args: argparse.Namespace) -> int:
    from server.accounts import audit, users

    password, generated = _password(args)

    def action(db, hasher):
        user = users.get_user(db, args.name)
        users.set_password(db, hasher, user, password)
        audit.record(db, None, "user.reset_password", target_type="user", target_id=user.id)
        return [f"password of {user.username} set; their sessions ended"] + (
            [f"password: {password}"] if generated else [])

    return _run(args, action)


def add_assignment(args: argparse.Namespace) -> int:
    from pydantic import ValidationError

    from server.accounts import assignments, audit, courses
    from server.api.schemas import AssignmentPolicyIn
    from server.api.state import load_catalogue
    from server.settings import Settings

    try:
        policy = AssignmentPolicyIn(
            release_at=args.release, due_at=args.due,
            late_penalty_per_day=args.late_penalty_per_day,
            late_penalty_cap=args.late_penalty_cap, submission_limit=args.limit,
            submission_period_s=args.period_s, published=not args.draft,
            scores_published=args.publish_scores)
    except ValidationError as exc:
        err = exc.errors()[0]
        print(f"showlab admin add-assignment: {err['loc'][0]}: {err['msg']}", file=sys.stderr)
        return EXIT_BAD_INPUT

    def action(db, _hasher):
        course = courses.find_course(db, args.course)
        loaded = assignments.catalogue_entry(load_catalogue(Settings()), args.slug)
        row = assignments.create_assignment(db, course, loaded, **policy.model_dump())
        audit.record(db, None, "assignment.create", target_type="assignment",
                     target_id=row.id, course_id=course.id, slug=row.slug)
        state = "published" if row.published else "a draft"
        return [f"added {row.slug} to {course.code} (assignment id {row.id}, {state})"]

    return _run(args, action)
