"""The app in-process (no uvicorn): opening the server state (migrations, demo data, the
secret key), the Secure cookie switch, and that a request failing half-way leaves no record."""

from __future__ import annotations

import stat

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import func, select

from server.api import create_app
from server.api.state import open_state
from server.db.engine import transaction
from server.db.models import Course, Formation, User
from server.errors import ConfigError
from server.settings import Settings, load_or_create_secret
from tests.server.conftest import fast_settings
from tests.server.seed import PASSWORD, seed_world


def count(state, model) -> int:
    with transaction(state.sessions) as db:
        return db.scalar(select(func.count()).select_from(model)) or 0


def test_embedded_default_seeds_demo_data_once(tmp_path) -> None:
    settings = fast_settings(tmp_path / "data")
    state, logins = open_state(settings)
    assert [x.username for x in logins] == ["instructor", "alice", "bob"]
    assert count(state, User) == 3 and count(state, Course) == 1
    client = TestClient(create_app(settings, state))
    alice = next(x for x in logins if x.username == "alice")
    me = client.post("/api/v1/auth/login", json={"username": "alice",
                                                 "password": alice.password})
    assert me.status_code == 200 and me.json()["user"]["courses"][0]["code"] == "demo"
    again, logins_again = open_state(settings)
    assert logins_again == [] and count(again, User) == 3
    assert (tmp_path / "data" / "showlab.db").exists()


def test_demo_off_and_external_databases_get_none(tmp_path, database_url) -> None:
    off = fast_settings(tmp_path / "off", demo=False)
    assert open_state(off)[1] == [] and count(open_state(off)[0], User) == 0
    external = fast_settings(tmp_path / "ext", database_url=database_url)
    assert external.demo_enabled is False
    assert open_state(external)[1] == []
    asked = fast_settings(tmp_path / "ext", database_url=database_url, demo=True)
    assert len(open_state(asked)[1]) == 3


def test_settings_defaults_and_environment(tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    for key in ("SHOWLAB_DATA_DIR", "SHOWLAB_DATABASE_URL", "SHOWLAB_DEMO"):
        monkeypatch.delenv(key, raising=False)
    default = Settings()
    assert default.database == f"sqlite:///{tmp_path / 'showlab-data' / 'showlab.db'}"
    assert default.is_embedded and default.demo_enabled
    monkeypatch.setenv("SHOWLAB_DATABASE_URL", "postgresql+psycopg://u:p@h/db")
    monkeypatch.setenv("SHOWLAB_DEMO", "0")
    env = Settings()
    assert env.database == "postgresql+psycopg://u:p@h/db" and not env.demo_enabled


def test_secret_key_is_made_once_and_private(tmp_path) -> None:
    path = tmp_path / "data" / "secret_key"
    first = load_or_create_secret(path)
    assert len(first) == 64 and load_or_create_secret(path) == first
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert list(path.parent.iterdir()) == [path]          # no partial file left
    path.write_text("short\n")
    with pytest.raises(ValueError, match="too short"):
        load_or_create_secret(path)
    assert Settings(data_dir=tmp_path, secret_key="k" * 32).secret == b"k" * 32
    with pytest.raises(ConfigError, match="at least 32"):
        _ = Settings(data_dir=tmp_path, secret_key="short").secret


def test_cookie_secure_always(tmp_path) -> None:
    settings = fast_settings(tmp_path / "data", cookie_secure="always", demo=False)
    seed_world(settings.database)
    client = TestClient(create_app(settings))
    answer = client.post("/api/v1/auth/login", json={"username": "stu_a", "password": PASSWORD})
    assert answer.status_code == 200
    assert all("secure" in h.lower() for h in answer.headers.get_list("set-cookie"))


def test_a_request_failing_half_way_leaves_no_record(tmp_path, monkeypatch,
                                                     database_url) -> None:
    """The formation row is flushed, then the answer fails: the whole request is rolled back
    and the client gets the 500 error shape."""
    settings = fast_settings(tmp_path / "data", database_url=database_url, demo=False)
    seed_world(database_url)
    state, _ = open_state(settings)
    client = TestClient(create_app(settings, state), raise_server_exceptions=False)
    csrf = client.post("/api/v1/auth/login", json={"username": "loner", "password": PASSWORD}
                       ).json()["csrf_token"]
    before = count(state, Formation)

    def fail(*_args, **_kwargs):
        raise RuntimeError("disk on fire")

    monkeypatch.setattr("server.api.routes.formations.FormationOut.model_validate", fail)
    answer = client.post("/api/v1/formations", headers={"X-CSRF-Token": csrf},
                         json={"points": [[0, 0, 1]], "colors": [[0, 0, 0]]})
    assert answer.status_code == 500
    assert answer.json()["error"]["code"] == "internal_error"
    assert "disk on fire" not in answer.text
    assert count(state, Formation) == before


def test_a_constraint_violation_is_a_conflict(tmp_path, monkeypatch) -> None:
    """Two requests racing to make the same unique row: the loser gets 409, not 500."""
    from sqlalchemy.exc import IntegrityError

    settings = fast_settings(tmp_path / "data", demo=False)
    seed_world(settings.database)
    client = TestClient(create_app(settings), raise_server_exceptions=False)
    csrf = client.post("/api/v1/auth/login", json={"username": "loner", "password": PASSWORD}
                       ).json()["csrf_token"]

    def race(*_args, **_kwargs):
        raise IntegrityError("INSERT ...", {}, Exception("UNIQUE constraint failed"))

    monkeypatch.setattr("server.api.routes.tokens.create_token", race)
    answer = client.post("/api/v1/tokens", json={"name": "x"}, headers={"X-CSRF-Token": csrf})
    assert answer.status_code == 409 and answer.json()["error"]["code"] == "conflict"


def test_paginate_counts_every_row_and_gives_the_page_in_order(tmp_path) -> None:
    """One entity, one column or several: ``to_out`` gets the value or the row; ``total``
    counts the whole query (joins and order included), a page past the end is empty."""
    from server.api.deps import PageParams
    from server.api.paging import paginate, paginate_list
    from server.db.engine import make_engine, make_session_factory
    from server.db.models import Enrolment

    settings = fast_settings(tmp_path / "data", demo=False)
    seed_world(settings.database)
    with transaction(make_session_factory(make_engine(settings.database))) as db:
        names = sorted(db.scalars(select(User.username)).all())
        members = db.scalar(select(func.count()).select_from(Enrolment))
        by_name = select(User).order_by(User.username)
        page = paginate(db, by_name, PageParams(1, 2), lambda user: user.username)
        assert (page.items, page.total, page.offset, page.limit) == (names[1:3], len(names), 1, 2)
        column = paginate(db, select(User.username).order_by(User.username.desc()),
                          PageParams(0, 3), str.upper)
        assert column.items == [n.upper() for n in names[::-1][:3]]
        joined = paginate(db, select(Enrolment, User).join(User)
                          .order_by(User.username, Enrolment.id),
                          PageParams(0, 1000), lambda row: (row[0].user_id == row[1].id))
        assert joined.total == members == len(joined.items) and all(joined.items)
        past = paginate(db, by_name, PageParams(len(names), 5), lambda user: user)
        assert (past.items, past.total) == ([], len(names))
    listed = paginate_list(names, PageParams(2, 2), len)
    assert (listed.items, listed.total) == ([len(n) for n in names[2:4]], len(names))
