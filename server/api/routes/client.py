"""``GET /client/<wheel>``: the student library, so a student installs it with one command,
``pip install http://<server>/client/showlab_client-<version>-py3-none-any.whl`` (the
assignment page shows it). No login: the library holds nothing of the course. Built from the
server's own tree on first use and kept (:mod:`server.sessions.wheel`)."""

from __future__ import annotations

from fastapi import APIRouter, Response

from server.errors import NotFound
from server.sessions.wheel import URL_PATH, client_wheel

router = APIRouter(prefix=URL_PATH, tags=["client"])
#: The wheel's media type (PEP 427 names none; pip reads the file name).
WHEEL_MEDIA = "application/zip"


@router.get("/{filename}", response_class=Response,
            responses={200: {"content": {WHEEL_MEDIA: {}}}, 404: {}})
def get_client_wheel(filename: str) -> Response:
    """The student library's wheel (``client_api`` with numpy, pydantic, websockets)."""
    wheel = client_wheel()
    if filename != wheel.filename:
        raise NotFound(f"no {filename} here; this server's student library is "
                       f"{URL_PATH}/{wheel.filename}")
    return Response(wheel.data, media_type=WHEEL_MEDIA, headers={
        "Content-Disposition": f'attachment; filename="{wheel.filename}"',
        "Cache-Control": "public, max-age=3600"})
