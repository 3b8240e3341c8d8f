"""``showlab admin``: users, courses, enrolments, Canvas roster import, password reset — on
SQLite and PostgreSQL, each action one transaction with an audit entry."""

from __future__ import annotations

import csv
import io
import stat

import pytest
from argon2 import PasswordHasher
from sqlalchemy import select

from server.accounts.passwords import verify_password
from server.accounts.roster import display_name, parse_roster
from server.cli import main
from server.db.engine import make_engine, make_session_factory, transaction
from server.db.models import AuditEntry, Enrolment, Session, User
from server.errors import InvalidInput
from tests.server.live import FAST_HASHING

HASHER = PasswordHasher(time_cost=1, memory_cost=64, parallelism=1)
ROSTER = ('"Student","ID","SIS User ID","SIS Login ID","Section","Flight (123)"\n'
          '"    Points Possible","","","","","10"\n'
          '"Doe, Jane","101","S1","JDoe","Sec A","8"\n'
          '"Student, Test","999","","","Sec A",""\n'
          '"Roe, Rich","102","S2","","Sec B","9"\n')


@pytest.fixture
def admin(monkeypatch, tmp_path, database_url):
    """Run ``showlab admin ...`` in-process on a fresh database; returns (run, session)."""
    monkeypatch.setenv("SHOWLAB_DATA_DIR", str(tmp_path / "data"))
    monkeypatch.setenv("SHOWLAB_DATABASE_URL", database_url)
    for key, value in FAST_HASHING.items():
        monkeypatch.setenv(key, value)
    engine = make_engine(database_url)

    def run(*argv: str, stdin: str = "") -> int:
        monkeypatch.setattr("sys.stdin", io.StringIO(stdin))
        return main(["admin", *argv])

    yield run, make_session_factory(engine)
    engine.dispose()


def users_of(factory) -> dict[str, User]:
    with transaction(factory) as db:
        return {u.username: u for u in db.scalars(select(User))}


def test_create_user_course_and_enrol(admin, capsys) -> None:
    run, factory = admin
    assert run("create-user", "Prof", "--role", "instructor") == 0
    printed = capsys.readouterr().out
    password = printed.split("password: ")[1].strip()
    assert run("create-user", "ta1", "--role", "student", "--password-stdin",
               stdin="a-good-password\n") == 0
    assert "password:" not in capsys.readouterr().out
    found = users_of(factory)
    assert verify_password(HASHER, found["prof"].password_hash, password)
    assert verify_password(HASHER, found["ta1"].password_hash, "a-good-password")
    assert run("create-course", "AE4320", "--title", "Drone shows") == 0
    assert run("enrol", "ae4320", "prof", "--role", "instructor") == 0
    assert run("enrol", "ae4320", "ta1", "--role", "ta", "--section", "lab") == 0
    with transaction(factory) as db:
        roles = {(e.user.username, e.role.value, e.section) for e in db.scalars(select(Enrolment))}
        actions = [a.action for a in db.scalars(select(AuditEntry).order_by(AuditEntry.id))]
    assert roles == {("prof", "instructor", ""), ("ta1", "ta", "lab")}
    assert actions == ["user.create", "user.create", "course.create", "enrolment.set",
                       "enrolment.set"]


def test_bad_input_is_one_line_and_exit_2(admin, capsys) -> None:
    run, factory = admin
    assert run("create-user", "prof", "--role", "admin") == 0
    capsys.readouterr()
    assert run("create-user", "PROF", "--role", "student") == 2
    err = capsys.readouterr().err.strip()
    assert err == "showlab admin create-user: user 'prof' already exists"
    assert run("create-user", "x", "--role", "student", "--password-stdin", stdin="short\n") == 2
    assert "at least 8" in capsys.readouterr().err
    assert run("enrol", "nope", "prof", "--role", "ta") == 2
    assert "no course 'nope'" in capsys.readouterr().err
    assert set(users_of(factory)) == {"prof"}


def test_import_canvas_roster(admin, tmp_path, capsys) -> None:
    run, factory = admin
    roster = tmp_path / "roster.csv"
    roster.write_text("\ufeff" + ROSTER)
    creds = tmp_path / "creds.csv"
    assert run("create-course", "ae4320") == 0
    assert run("create-user", "jdoe", "--role", "student") == 0      # exists already
    assert run("enrol", "ae4320", "jdoe", "--role", "ta") == 0       # and is a TA
    assert run("import-roster", "ae4320", str(roster), "--credentials", str(creds)) == 0
    assert "2 students in the roster, 1 new accounts, 1 new enrolments" in capsys.readouterr().out
    found = users_of(factory)
    assert set(found) == {"jdoe", "s2"}
    assert (found["s2"].display_name, found["s2"].canvas_id, found["s2"].sis_user_id) == \
        ("Rich Roe", "102", "S2")
    assert found["jdoe"].sis_login_id == "JDoe" and found["jdoe"].canvas_id == "101"
    rows = list(csv.DictReader(creds.open()))
    assert [r["username"] for r in rows] == ["s2"]                   # only new accounts
    assert verify_password(HASHER, found["s2"].password_hash, rows[0]["password"])
    assert stat.S_IMODE(creds.stat().st_mode) == 0o600
    with transaction(factory) as db:
        enrolled = {(e.user.username, e.role.value, e.section)
                    for e in db.scalars(select(Enrolment))}
    assert enrolled == {("jdoe", "ta", "Sec A"), ("s2", "student", "Sec B")}   # TA kept
    assert run("import-roster", "ae4320", str(roster)) == 0          # again: no change
    assert "0 new accounts, 0 new enrolments" in capsys.readouterr().out


def test_a_bad_roster_row_imports_nothing(admin, tmp_path, capsys) -> None:
    run, factory = admin
    roster = tmp_path / "roster.csv"
    roster.write_text(ROSTER + '"Bad, Name","103","","bad login","Sec A","1"\n')
    assert run("create-course", "ae4320") == 0
    assert run("import-roster", "ae4320", str(roster)) == 2
    assert "roster line 6: username 'bad login'" in capsys.readouterr().err
    assert users_of(factory) == {}


def test_reset_password_ends_sessions(admin, capsys) -> None:
    from server.accounts.sessions import create_session

    run, factory = admin
    assert run("create-user", "alice", "--role", "student") == 0
    with transaction(factory) as db:
        create_session(db, db.scalar(select(User)), 3600)
    assert run("reset-password", "alice", "--password-stdin", stdin="new-password-1\n") == 0
    with transaction(factory) as db:
        assert db.scalars(select(Session)).all() == []
        assert verify_password(HASHER, db.scalar(select(User)).password_hash, "new-password-1")
    assert run("reset-password", "nobody") == 2


def test_roster_parsing() -> None:
    assert display_name("Doe, Jane") == "Jane Doe" and display_name("Cher") == "Cher"
    assert [r.username for r in parse_roster(ROSTER)] == ["JDoe", "S2"]
    only_id = parse_roster('"Student","ID"\n"Roe, Rich","102"\n')
    assert only_id[0].username == "canvas-102"
    with pytest.raises(InvalidInput, match="missing column"):
        parse_roster('"Name","Email"\n"x","y"\n')
    with pytest.raises(InvalidInput, match="line 2"):
        parse_roster('"Student","ID"\n"Roe, Rich",""\n')


def test_add_assignment(admin, capsys) -> None:
    from server.db.models import Assignment

    run, factory = admin
    assert run("create-course", "ae4320") == 0
    assert run("add-assignment", "ae4320", "crossing_swap", "--due", "2027-03-01T23:59",
               "--late-penalty-per-day", "0.1", "--late-penalty-cap", "0.3", "--limit", "5",
               "--draft") == 0
    assert "added crossing_swap to ae4320" in capsys.readouterr().out
    assert run("add-assignment", "ae4320", "crossing_swap") == 2
    assert "already has assignment 'crossing_swap'" in capsys.readouterr().err
    assert run("add-assignment", "ae4320", "no_such") == 2
    assert "no assignment folder 'no_such'" in capsys.readouterr().err
    assert run("add-assignment", "ae4320", "lit_shape", "--late-penalty-cap", "2") == 2
    assert "late_penalty_cap" in capsys.readouterr().err
    with transaction(factory) as db:
        row = db.scalar(select(Assignment))
        assert (row.slug, row.published, row.submission_limit) == ("crossing_swap", False, 5)
        assert row.due_at.isoformat() == "2027-03-01T23:59:00+00:00"
        assert (row.late_penalty_per_day, row.late_penalty_cap) == (0.1, 0.3)
        assert row.max_score == sum(c["weight"] for c in row.spec["rubric"])
        actions = [a.action for a in db.scalars(select(AuditEntry))]
    assert actions == ["course.create", "assignment.create"]
