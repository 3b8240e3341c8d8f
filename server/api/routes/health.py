"""``GET /healthz``: the server answers and its database does (no login needed; for load
balancers and docker-compose health checks). 503 when the database does not answer."""

from __future__ import annotations

from fastapi import APIRouter
from fastapi.responses import JSONResponse
from sqlalchemy.exc import SQLAlchemyError

from server.api.deps import State
from server.api.schemas import HealthOut
from server.db.migrate import current_revision

router = APIRouter(tags=["health"])


@router.get("/healthz", response_model=HealthOut, responses={503: {"model": HealthOut}})
def healthz(state: State) -> HealthOut | JSONResponse:
    try:  # reading the schema revision is itself the round trip that proves the database
        revision = current_revision(state.engine)
    except SQLAlchemyError:
        return JSONResponse(HealthOut(status="unavailable", database="unreachable",
                                      revision=None).model_dump(), status_code=503)
    return HealthOut(status="ok", database="ok", revision=revision)
