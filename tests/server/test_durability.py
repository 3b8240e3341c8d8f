"""A killed server (SIGKILL, right after answering) loses nothing it acknowledged; the first
start of the embedded default prints demo logins that work, and a restart prints none."""

from __future__ import annotations

import re

import pytest

from tests.server.conftest import fresh_postgres_database
from tests.server.live import LiveServer
from tests.server.seed import PASSWORD, seed_world

CSRF = "X-CSRF-Token"


def acknowledged_writes(server: LiveServer, username: str, password: str) -> tuple[int, str]:
    """Log in, store a formation and make a token; return the formation id and token."""
    with server.client() as c:
        csrf = {CSRF: c.post("/auth/login", json={"username": username, "password": password}
                             ).json()["csrf_token"]}
        made = c.post("/formations", json={"name": "kept", "points": [[0, 0, 4]],
                                           "colors": [[1, 2, 3]]}, headers=csrf)
        token = c.post("/tokens", json={"name": "kept"}, headers=csrf)
    assert made.status_code == 201 and token.status_code == 201
    return made.json()["id"], token.json()["secret"]


def assert_kept(server: LiveServer, formation_id: int, token: str) -> None:
    with server.client(headers={"Authorization": f"Bearer {token}"}) as c:
        got = c.get(f"/formations/{formation_id}")
    assert got.status_code == 200 and got.json()["name"] == "kept"


def test_embedded_demo_start_and_kill(tmp_path) -> None:
    server = LiveServer(tmp_path / "data").start()
    logins = dict(re.findall(r"^  (?:instructor|student)\s+(\S+)\s+(\S+)$", server.output,
                             re.MULTILINE))
    assert set(logins) == {"instructor", "alice", "bob"}
    fid, token = acknowledged_writes(server, "alice", logins["alice"])
    server.kill()
    server.start()
    try:
        assert server.output.count("demo data created") == 1        # not again
        kept = tmp_path / "data" / "demo-logins.txt"               # but said where they are
        assert f"Demo logins: {kept}" in server.output
        assert kept.stat().st_mode & 0o777 == 0o600 and "alice" in kept.read_text()
        assert "Showlab is starting at http://127.0.0.1:" in server.output
        assert_kept(server, fid, token)
    finally:
        server.stop()


def test_postgres_start_has_no_demo_and_survives_a_kill(tmp_path) -> None:
    with fresh_postgres_database() as url:
        server = LiveServer(tmp_path / "data", url).start()
        try:
            assert "demo data" not in server.output
            seed_world(url)                           # accounts made while it runs
            fid, token = acknowledged_writes(server, "stu_b", PASSWORD)
            server.kill()
            server.start()
            assert_kept(server, fid, token)
        finally:
            server.stop()


@pytest.mark.parametrize("bad", ["mysql://u@h/db", "postgresql+psycopg2://u@h/db"])
def test_an_unsupported_database_url_is_named(tmp_path, monkeypatch, capsys, bad: str) -> None:
    from server.cli import main

    monkeypatch.setenv("SHOWLAB_DATA_DIR", str(tmp_path))
    monkeypatch.setenv("SHOWLAB_DATABASE_URL", bad)
    assert main(["serve"]) == 2
    err = capsys.readouterr().err
    assert "postgresql+psycopg://" in err and "Traceback" not in err
