"""Reverse proxy to a show's loopback viser server: HTTP GETs and the WebSocket.

:func:`proxy_get` forwards one GET (the viser client page and anything beneath it) and hands
back the answer's bytes as they came (gzip included). :func:`pump` joins a browser's WebSocket
to a new connection to the viser server with the subprotocol the browser asked for (viser
checks its version there) and copies messages both ways, unchanged, until either side closes;
then it closes the other with the same code. Each browser is its own viser client (its own
camera and panel); viser fans the scene out to them.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging

import httpx
import websockets
from starlette.responses import Response
from starlette.websockets import WebSocket, WebSocketDisconnect, WebSocketState
from websockets.asyncio.client import ClientConnection, connect

log = logging.getLogger("showlab.watch")

#: Answer headers of the viser server passed on to the browser.
PASSED_HEADERS = ("content-type", "content-encoding")
#: Close codes that cannot be sent in a close frame, and what to send instead.
_UNSENDABLE = {1005: 1000, 1006: 1011, 1015: 1011}


async def proxy_get(port: int, path: str, accept_encoding: str | None) -> Response:
    """``GET http://127.0.0.1:{port}/{path}``, answered as it came (status, type, encoding)."""
    headers = {"accept-encoding": accept_encoding or "identity"}
    async with httpx.AsyncClient(timeout=30.0) as client, client.stream(
            "GET", f"http://127.0.0.1:{port}/{path}", headers=headers) as answer:
        body = b"".join([chunk async for chunk in answer.aiter_raw()])
    passed = {k: v for k, v in answer.headers.items() if k.lower() in PASSED_HEADERS}
    return Response(body, status_code=answer.status_code, headers=passed)


async def pump(browser: WebSocket, port: int) -> None:
    """Proxy ``browser`` (not yet accepted) to the viser server on ``port`` until either side
    closes. If the viser server cannot be reached, the browser is accepted and closed at once
    with 1011 and the reason (the viser client then retries every second)."""
    subprotocols = browser.scope.get("subprotocols") or []
    try:
        upstream = await connect(f"ws://127.0.0.1:{port}", subprotocols=subprotocols or None,
                                 max_size=None, compression=None, open_timeout=10.0)
    except (OSError, TimeoutError, websockets.InvalidHandshake) as exc:
        log.warning("the viewer on port %d did not answer: %s", port, exc)
        await browser.accept(subprotocol=subprotocols[0] if subprotocols else None)
        await browser.close(code=1011, reason="the show's viewer is not available; retrying")
        return
    try:
        await browser.accept(subprotocol=upstream.subprotocol)
        tasks = [asyncio.create_task(_downstream(upstream, browser)),
                 asyncio.create_task(_upstream(browser, upstream))]
        done, pending = await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
        for task in pending:
            task.cancel()
        await asyncio.gather(*pending, return_exceptions=True)
        for task in done:
            if not task.cancelled() and task.exception() is not None:
                log.warning("watch proxy stopped: %r", task.exception())
    finally:
        await upstream.close()
        if browser.application_state != WebSocketState.DISCONNECTED and \
                browser.client_state != WebSocketState.DISCONNECTED:
            code = upstream.close_code or 1000
            with contextlib.suppress(RuntimeError, WebSocketDisconnect, OSError):
                await browser.close(code=_UNSENDABLE.get(code, code),
                                    reason=upstream.close_reason or "")


async def _downstream(upstream: ClientConnection, browser: WebSocket) -> None:
    """viser -> browser, until viser closes (or the browser went away meanwhile)."""
    with contextlib.suppress(websockets.ConnectionClosed, WebSocketDisconnect, OSError):
        async for message in upstream:
            if isinstance(message, bytes):
                await browser.send_bytes(message)
            else:
                await browser.send_text(message)


async def _upstream(browser: WebSocket, upstream: ClientConnection) -> None:
    """browser -> viser, until the browser closes."""
    while True:
        message = await browser.receive()
        if message["type"] == "websocket.disconnect":
            return
        data = message.get("bytes")
        await upstream.send(data if data is not None else message.get("text", ""))
