"""``GET|POST /formations``, ``GET|DELETE /formations/{id}``: the current user's formations.

The body of a POST is the planner's formation JSON (``"format": "showlab-formation"``, or
just ``name``, ``points`` (N,3) metres and ``colors`` (N,3) 0..255): its shape is checked by
``FormationIn`` (422 ``invalid_request`` naming the field), then it is read by
``planner.io.formation_from_json_dict`` (422 ``invalid_input`` with its message, e.g. a colour
count that does not match). At most ``max_formation_points`` points (413). Someone else's
formation answers 404.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Body, Response, status
from sqlalchemy import select
from sqlalchemy.orm import Session as DbSession

from planner.io import formation_from_json_dict, formation_to_json_dict
from server.api.deps import CurrentUser, Db, ObjectId, Page, State
from server.api.paging import paginate
from server.api.schemas import FormationIn, FormationOut, FormationSummary
from server.api.schemas import Page as PageOut
from server.db.models import Formation, User
from server.errors import InvalidInput, NotFound, TooLarge

router = APIRouter(prefix="/formations", tags=["formations"])
FormationBody = Annotated[FormationIn, Body(examples=[{
    "format": "showlab-formation", "version": 1, "name": "pair",
    "points": [[0, 0, 10], [2, 0, 10]], "colors": [[255, 0, 0], [0, 0, 255]]}])]


def _own(db: DbSession, user: User, formation_id: int) -> Formation:
    row = db.get(Formation, formation_id)
    if row is None or row.owner_id != user.id:
        raise NotFound(f"no formation {formation_id}")
    return row


@router.get("", response_model=PageOut[FormationSummary], responses={401: {}})
def get_formations(user: CurrentUser, db: Db, page: Page) -> PageOut[FormationSummary]:
    """Your formations, newest first (without their points: GET one for those)."""
    query = select(Formation).where(Formation.owner_id == user.id).order_by(Formation.id.desc())
    return paginate(db, query, page, FormationSummary.model_validate)


@router.post("", response_model=FormationOut, status_code=status.HTTP_201_CREATED,
             responses={401: {}, 413: {}, 422: {}})
def post_formation(body: FormationBody, user: CurrentUser, db: Db, state: State) -> FormationOut:
    """Store a formation (normalised: float points, integer colours, the format tag)."""
    most = state.settings.max_formation_points
    if len(body.points) > most:
        raise TooLarge(f"the formation has {len(body.points)} points; at most {most} are "
                       "accepted", {"max_points": most})
    name = body.name.strip()
    if not name:
        raise InvalidInput("the formation's name must not be blank")
    try:
        formation = formation_from_json_dict(body.model_dump())
    except ValueError as exc:
        raise InvalidInput(f"not a valid formation: {exc}") from exc
    row = Formation(owner_id=user.id, name=name, n_points=len(formation),
                    data=formation_to_json_dict(formation))
    db.add(row)
    db.flush()
    return FormationOut.model_validate(row)


@router.get("/{formation_id}", response_model=FormationOut, responses={401: {}, 404: {}})
def get_formation(formation_id: ObjectId, user: CurrentUser, db: Db) -> FormationOut:
    return FormationOut.model_validate(_own(db, user, formation_id))


@router.delete("/{formation_id}", status_code=status.HTTP_204_NO_CONTENT,
               responses={401: {}, 404: {}})
def delete_formation(formation_id: ObjectId, user: CurrentUser, db: Db) -> Response:
    db.delete(_own(db, user, formation_id))
    return Response(status_code=status.HTTP_204_NO_CONTENT)
