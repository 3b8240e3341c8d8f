"""Live sessions: ``WS /sessions`` flies one, ``GET /sessions`` lists them, ``GET
/sessions/{id}`` (``/recording``, ``/report``) and ``DELETE /sessions/{id}``.

The WebSocket speaks :mod:`client_api.protocol` (docs/live.md): the script's first message is
an ``OpenSession``; the server answers with a ``Reply`` carrying the show and the session, then
one ``Reply`` per ``Request``. This handler authenticates the script, opens its session and
then hands the connection's socket to the session's worker process
(:mod:`server.sessions.socket_handoff`), which serves the requests itself, so no request passes
through the server's event loop; once the conversation ends (or the session is ended through
the API, or the server stops) the handler ends the session and closes the connection with the
reason. A session is visible to its owner, admins and its course's staff; to anyone else it
does not exist (404).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from datetime import datetime
from typing import Annotated

from fastapi import APIRouter, Depends, Request, Response, WebSocket, status
from fastapi.responses import FileResponse
from pydantic import BaseModel, ValidationError
from starlette.concurrency import run_in_threadpool
from starlette.websockets import WebSocketDisconnect, WebSocketState

from client_api.protocol import PROTOCOL_VERSION, OpenSession, Reply, ReplyError
from server.api.deps import CurrentUser, Db, Page
from server.api.errors import error_response
from server.api.schemas import Page as PageOut
from server.db.engine import transaction
from server.errors import NotAuthenticated, NotFound, ShowlabError
from server.sessions.conversation import DISCONNECTED
from server.sessions.limits import SessionLimitReached
from server.sessions.people import Principal, connection_user, principal
from server.sessions.process import WorkerLost
from server.sessions.registry import SessionRegistry, registry_of
from server.sessions.session import LiveSession, SessionCancelled, SessionStatus
from server.sessions.shows import LiveShow, ShowRefused, live_show
from server.sessions.socket_handoff import EXTENSION, HandedSocket, HandoffRefused, SocketHandoff

router = APIRouter(prefix="/sessions", tags=["sessions"])
log = logging.getLogger("showlab.sessions")
#: WebSocket close codes: normal end, policy (refused, idle, a protocol violation), server error.
CLOSE_NORMAL, CLOSE_POLICY, CLOSE_ERROR = 1000, 1008, 1011
#: Longest close reason a WebSocket close frame carries, bytes.
MAX_REASON_BYTES = 123


class SessionOut(BaseModel):
    """A live or recent session (``recording``: kept, downloadable)."""

    id: str
    owner: str
    status: str
    reason: str
    n_drones: int
    speed: float
    keep: bool
    assignment_id: int | None
    scenario: str | None
    created_at: datetime
    ended_at: datetime | None
    time_s: float
    messages: int
    watchers: int
    score: float | None
    max_score: float | None
    recording: bool
    #: The run a kept scenario session became (``GET /api/v1/runs/{run_id}``), else None.
    run_id: int | None

    @classmethod
    def of(cls, s: LiveSession) -> SessionOut:
        return cls(id=s.id, owner=s.owner_name, status=s.status.value, reason=s.reason,
                   n_drones=s.n_drones, speed=s.speed, keep=s.keep,
                   assignment_id=s.assignment_id, scenario=s.scenario, created_at=s.created_at,
                   ended_at=s.ended_at, time_s=s.time_s, messages=s.messages,
                   watchers=s.hub.subscribers, score=s.score, max_score=s.max_score,
                   recording=s.recording_path is not None, run_id=s.run_id)


def get_registry(request: Request) -> SessionRegistry:
    return registry_of(request.app)


Registry = Annotated[SessionRegistry, Depends(get_registry)]


def caller(user: CurrentUser, db: Db) -> Principal:
    return principal(db, user)


Caller = Annotated[Principal, Depends(caller)]


@router.get("", response_model=PageOut[SessionOut], responses={401: {}})
def get_sessions(who: Caller, registry: Registry, page: Page) -> PageOut[SessionOut]:
    """Your live and recent sessions, live first, newest first (staff: their courses' too)."""
    found = registry.visible(who)
    items = [SessionOut.of(s) for s in found[page.offset:page.offset + page.limit]]
    return PageOut[SessionOut](items=items, total=len(found), offset=page.offset,
                               limit=page.limit)


@router.get("/{session_id}", response_model=SessionOut, responses={401: {}, 404: {}})
def get_session(session_id: str, who: Caller, registry: Registry) -> SessionOut:
    """One session: its status, show time, and score once kept."""
    return SessionOut.of(registry.find(session_id, who))


@router.delete("/{session_id}", status_code=status.HTTP_204_NO_CONTENT,
               responses={401: {}, 404: {}})
async def delete_session(session_id: str, who: Caller, registry: Registry) -> Response:
    """End a live session now (its script gets a TransportError saying so); it stays
    listed."""
    session = registry.find(session_id, who)
    await registry.close(session, SessionStatus.ENDED, f"ended by {who.username}")
    return Response(status_code=status.HTTP_204_NO_CONTENT)


#: Kept file -> (media type, download name's end).
KEPT = {"recording": ("application/octet-stream", "recording.npz"),
        "report": ("application/json", "report.json")}


def _kept(registry: SessionRegistry, who: Principal, session_id: str,
          name: str) -> FileResponse:
    session = registry.find(session_id, who)
    path = session.recording_path if name == "recording" else session.report_path
    if path is None:
        raise NotFound(f"session {session_id} kept no {name} (open it with keep=True / "
                       "SHOWLAB_KEEP=1 and finish the show)")
    media, filename = KEPT[name]
    return FileResponse(path, media_type=media, filename=f"session_{session_id}_{filename}")


@router.get("/{session_id}/recording", response_class=FileResponse,
            responses={200: {"content": {"application/octet-stream": {}}}, 401: {}, 404: {}})
def get_session_recording(session_id: str, who: Caller, registry: Registry) -> FileResponse:
    """The kept show (``recording.npz``: ``showlab view`` plays it)."""
    return _kept(registry, who, session_id, "recording")


@router.get("/{session_id}/report", response_class=FileResponse,
            responses={200: {"content": {"application/json": {}}}, 401: {}, 404: {}})
def get_session_report(session_id: str, who: Caller, registry: Registry) -> FileResponse:
    """The kept show's report (``planner.report`` JSON)."""
    return _kept(registry, who, session_id, "report")


# ------------------------------------------------------------------ the WebSocket
@router.websocket("")
async def live_session(websocket: WebSocket) -> None:
    """Fly a show: ``OpenSession`` first, then one ``Reply`` per ``Request``."""
    state = websocket.app.state.showlab
    registry = registry_of(websocket.app)
    try:
        who = await run_in_threadpool(_authenticate, state, websocket)
    except NotAuthenticated as exc:
        await websocket.send_denial_response(error_response(exc.status, exc.code, exc.message))
        return
    handoff: SocketHandoff | None = websocket.scope.get("extensions", {}).get(EXTENSION)
    if handoff is not None:
        handoff.plain()  # the worker that takes the socket frames plain messages
    await websocket.accept()
    if handoff is None:
        await _refuse(websocket, "protocol", "this course server cannot host live sessions: "
                      "serve it with `showlab serve` (its uvicorn hands each session's "
                      "connection to the session's simulator process)")
        return
    opened = await _open(websocket, state, registry, who, handoff)
    if opened is None:
        return
    session, handed = opened
    try:
        end = await _serve(websocket, registry, session, handed)
    except Exception:  # noqa: BLE001 - a server fault ends this session only
        log.exception("live session %s failed", session.id)
        end = (SessionStatus.FAILED, "the server failed running the session; the error is in "
               "its log")
    await registry.close(session, *end)
    if websocket.client_state is WebSocketState.CONNECTED:
        status_, reason = end
        code = CLOSE_NORMAL if status_ is SessionStatus.FINISHED else (
            CLOSE_ERROR if status_ is SessionStatus.FAILED else CLOSE_POLICY)
        await _close(websocket, code, reason)


def _authenticate(state, websocket: WebSocket) -> Principal:
    with transaction(state.sessions) as db:
        return principal(db, connection_user(db, websocket, state.settings.session_cookie))


async def _open(websocket: WebSocket, state, registry: SessionRegistry, who: Principal,
                handoff: SocketHandoff) -> tuple[LiveSession, HandedSocket] | None:
    """Read the OpenSession, make the session, take the connection's socket from uvicorn and
    answer with the show; None (the socket closed with the reason) if it cannot be opened."""
    limits = registry.limits
    try:
        first = await asyncio.wait_for(websocket.receive(), limits.idle_timeout_s)
    except TimeoutError:
        await _close(websocket, CLOSE_POLICY, "no OpenSession within the idle timeout")
        return None
    if first["type"] == "websocket.disconnect":
        return None
    try:
        opening = OpenSession.model_validate_json(_body(first))
    except ValidationError as exc:
        return await _refuse(websocket, "protocol", f"the first message must be an "
                             f"OpenSession ({exc.errors()[0]['msg']})")
    if opening.version != PROTOCOL_VERSION:
        return await _refuse(websocket, "protocol", (
            f"this client_api speaks Showlab protocol version {opening.version}, the course "
            f"server speaks version {PROTOCOL_VERSION}; install the client library version "
            "the course uses"))
    max_bytes = state.settings.max_script_bytes
    if len(opening.source.encode()) > max_bytes:
        return await _refuse(websocket, "limit", f"the script has {len(opening.source.encode())}"
                             f" bytes; a live session takes at most {max_bytes} (the "
                             "submission limit, SHOWLAB_MAX_SCRIPT_BYTES)")
    if 0 < opening.speed < 0.1:
        return await _refuse(websocket, "ValueError", f"speed {opening.speed:g} is too slow: "
                             "use 0 (as fast as possible) or at least 0.1")
    try:
        show = await run_in_threadpool(_live_show, state, who, opening, limits.max_show_s)
        session = registry.open(who, show, opening)
    except ShowRefused as exc:
        return await _refuse(websocket, exc.kind, str(exc))
    except SessionLimitReached as exc:
        return await _refuse(websocket, "limit", str(exc))
    except ShowlabError as exc:
        return await _refuse(websocket, "protocol", exc.message)
    try:
        show_info = await session.start()
    except SessionCancelled:  # ended (through the API, or the server stopping) while starting
        await _close(websocket, CLOSE_POLICY, session.reason or "the session was ended")
        return None
    except BaseException:
        await registry.close(session, SessionStatus.FAILED, "the show could not start")
        raise
    loop = asyncio.get_running_loop()

    def server_stopping() -> None:
        loop.create_task(registry.close(session, SessionStatus.ENDED,
                                        "the course server is stopping"))

    try:  # before the answer, so that nothing the script sends next is read here
        handed = handoff.take(on_shutdown=server_stopping)
    except HandoffRefused as exc:
        await registry.close(session, SessionStatus(exc.status), exc.reason)
        await _close(websocket, CLOSE_POLICY, exc.reason)
        return None
    try:
        await websocket.send_text(Reply(time_s=0.0, show=show_info, session=session.info)
                                  .model_dump_json())
    except WebSocketDisconnect:  # the script went while its show started
        await registry.close(session, SessionStatus.DISCONNECTED, DISCONNECTED)
        return None
    return session, handed


def _live_show(state, who: Principal, opening: OpenSession, max_show_s: float) -> LiveShow:
    from server.db.models import User

    with transaction(state.sessions) as db:
        user = db.get(User, who.user_id)
        assert user is not None
        return live_show(db, state.catalogue, user, opening, max_show_s)


async def _serve(websocket: WebSocket, registry: SessionRegistry, session: LiveSession,
                 handed: HandedSocket) -> tuple[SessionStatus, str]:
    """The session's worker answers the script on its socket until the show finishes, the
    connection ends, the script idles or the session is ended (through the API, or the server
    stopping); why it ended. A finishing request's reply is sent here, once what the show kept
    is stored."""
    try:
        status_, reason, reply = await session.fly(handed, registry.limits.idle_timeout_s)
    except SessionCancelled:
        return session.status, session.reason or "the session was ended"
    except WorkerLost as exc:
        log.error("live session %s: %s", session.id, exc)
        return SessionStatus.FAILED, str(exc)
    if reply is not None:
        try:
            await websocket.send_text(reply.decode())
        except WebSocketDisconnect:
            return SessionStatus.DISCONNECTED, DISCONNECTED
    return status_, reason


def _body(message: dict) -> str:
    """A received message's text (a binary frame is taken as UTF-8 JSON too)."""
    if message.get("text") is not None:
        return message["text"]
    return (message.get("bytes") or b"").decode(errors="replace")


async def _refuse(websocket: WebSocket, kind: str, message: str) -> None:
    await _send_error(websocket, kind, message)
    await _close(websocket, CLOSE_POLICY, message)
    return None


async def _send_error(websocket: WebSocket, kind: str, message: str) -> None:
    """A Reply carrying the refusal (the peer may be gone: then nothing)."""
    with contextlib.suppress(WebSocketDisconnect, RuntimeError):
        await websocket.send_text(Reply(time_s=0.0, error=ReplyError(kind=kind, message=message))
                                  .model_dump_json())


async def _close(websocket: WebSocket, code: int, reason: str) -> None:
    """Close with ``reason`` (cut to what a close frame carries); the peer may be gone."""
    cut = reason.encode()[:MAX_REASON_BYTES].decode(errors="ignore")
    try:
        await websocket.close(code, cut)
    except (RuntimeError, WebSocketDisconnect):  # the peer has gone
        pass
