"""Who may open, see and end a live session: tokens missing, wrong, expired, revoked; cookies
from this server's pages only; one user cannot see or end another's session; staff see their
course's; the protocol version is checked."""

from __future__ import annotations

from datetime import timedelta

import pytest
from sqlalchemy import update
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

from client_api import Show, TransportError
from client_api.protocol import PROTOCOL_VERSION, OpenSession, Reply
from client_api.transports.remote import RemoteTransport, sessions_url
from server.db.base import utcnow
from server.db.engine import make_engine
from server.db.models import ApiToken
from server.errors import NotFound
from server.sessions.people import Principal


def test_no_token_is_refused_before_any_session_opens(server):
    with pytest.raises(TransportError, match="needs an API token"):
        Show.remote(server.url, "")
    with pytest.raises(InvalidStatus) as refused, connect(sessions_url(server.url)):
        pass
    assert refused.value.response.status_code == 401
    assert b"Authorization: Bearer <token>" in refused.value.response.body


def test_a_wrong_token_is_refused_with_the_servers_reason(server):
    with pytest.raises(TransportError, match=r"\(401\): the API token is unknown, expired or "
                                             "revoked"):
        Show.remote(server.url, "slt_not-a-real-token", drones=1)


def test_an_expired_token_is_refused(server):
    secret, token_id = server.token("stu_b")
    engine = make_engine(server.database_url)
    with engine.begin() as conn:
        conn.execute(update(ApiToken).where(ApiToken.id == token_id)
                     .values(expires_at=utcnow() - timedelta(minutes=1)))
    engine.dispose()
    with pytest.raises(TransportError, match="unknown, expired or revoked"):
        Show.remote(server.url, secret, drones=1)


def test_a_revoked_token_is_refused(server):
    secret, token_id = server.token("stu_b")
    show = Show.remote(server.url, secret, drones=1, speed=0)  # works before
    show.finish()
    with server.login("stu_b") as c:
        assert c.delete(f"/tokens/{token_id}").status_code == 204
    with pytest.raises(TransportError, match="unknown, expired or revoked"):
        Show.remote(server.url, secret, drones=1)


def test_a_session_cookie_works_from_this_servers_pages_only(server):
    with server.login("stu_b") as c:
        cookie = f"showlab_session={c.cookies['showlab_session']}"
    url = sessions_url(server.url)
    with connect(url, additional_headers={"Cookie": cookie}, origin=server.url) as ws:
        ws.send(OpenSession(environment={"SHOWLAB_DRONES": "2"}).model_dump_json())
        assert Reply.model_validate_json(ws.recv()).show.n_drones == 2
    with pytest.raises(InvalidStatus) as refused, connect(
            url, additional_headers={"Cookie": cookie}, origin="http://evil.example"):
        pass
    assert b"not from http://evil.example" in refused.value.response.body


def test_a_client_of_another_protocol_version_is_told_both_versions(server):
    token, _ = server.token("stu_b")
    old = OpenSession(version=PROTOCOL_VERSION - 1)
    with pytest.raises(TransportError, match=(
            f"speaks Showlab protocol version {PROTOCOL_VERSION - 1}, the course server "
            f"speaks version {PROTOCOL_VERSION}")):
        RemoteTransport(server.url, token, old)


def test_one_user_cannot_see_or_end_anothers_session_but_their_courses_staff_can(server):
    token, _ = server.token("stu_a")
    show = Show.remote(server.url, token, drones=2, speed=0)
    sid = show.session.id
    try:
        for outsider in ("stu_a2", "stu_b", "instr_b", "loner"):
            with server.bearer(outsider) as c:
                assert c.get(f"/sessions/{sid}").status_code == 404, outsider
                assert c.delete(f"/sessions/{sid}").status_code == 404, outsider
                assert sid not in [s["id"] for s in c.get("/sessions").json()["items"]]
        stranger = Principal(user_id=10**6, username="x", admin=False, member_of=frozenset(),
                             staff_of=frozenset())
        with pytest.raises(NotFound):
            server.registry.find(sid, stranger)  # the in-process API refuses alike
        for staff in ("instr_a", "ta_a", "admin"):
            with server.bearer(staff) as c:
                assert sid in [s["id"] for s in c.get("/sessions").json()["items"]], staff
        assert show.connect(0).takeoff(1.0)  # still flying: nobody ended it
        with server.bearer("instr_a") as c:
            assert c.delete(f"/sessions/{sid}").status_code == 204
        with pytest.raises(TransportError, match="ended the session: ended by instr_a"):
            show.connect(1).takeoff(1.0)
        with server.bearer("stu_a") as c:
            got = c.get(f"/sessions/{sid}").json()
        assert got["status"] == "ended" and got["reason"] == "ended by instr_a"
    finally:
        show.transport.close()
