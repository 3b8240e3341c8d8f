"""``GET|POST /formations``, ``GET|PATCH|DELETE /formations/{id}``, the exports
``GET /formations/{id}/export.json|csv``, and the studio's ``POST /formations/preview`` and
``POST /formations/uploads``: the current user's formations.

The body of a POST is the planner's formation JSON (``"format": "showlab-formation"``, or
just ``name``, ``points`` (N,3) metres and ``colors`` (N,3) 0..255): its shape is checked by
``FormationIn`` (422 ``invalid_request`` naming the field), then it is read by
``planner.io.formation_from_json_dict`` (422 ``invalid_input`` with its message, e.g. a colour
count that does not match). At most ``max_formation_points`` points (413). Someone else's
formation answers 404. PATCH renames (``{"name"}``).

``POST /formations/preview`` runs the planner's generator on the parameters of
``server.shows.generators`` (422 ``invalid_request`` naming the field, as pydantic's errors do,
for a bad parameter or one the generator refuses) and answers the points and colours, or —
when the formation cannot keep its spacing — a relaxed layout with ``problems`` (each drone at
fault, its nearest neighbour and their distance) and the generator's ``message``. Nothing is
stored. ``POST /formations/uploads`` (multipart: ``kind`` image / mesh / csv, ``file``) keeps a
file the generator can read and answers its id; a wrong type, a file too large (413) or one
the planner's reader refuses (422) stores nothing.
"""

from __future__ import annotations

import csv
import io
import json
from typing import Annotated, Literal

from fastapi import APIRouter, Body, File, Form, Response, UploadFile, status
from fastapi.concurrency import run_in_threadpool
from fastapi.exceptions import RequestValidationError
from pydantic import BaseModel, ConfigDict, Field
from sqlalchemy import select

from planner.io import formation_from_json_dict, formation_to_json_dict
from server.api.deps import CurrentUser, Db, ObjectId, Page, State
from server.api.paging import paginate
from server.api.schemas import FormationIn, FormationOut, FormationSummary
from server.api.schemas import Page as PageOut
from server.db.models import Formation
from server.errors import InvalidInput, TooLarge
from server.shows import uploads
from server.shows.generators import UPLOADED, GeneratorParams, ParamError
from server.shows.library import own_formation, rename_formation
from server.shows.preview import preview

router = APIRouter(prefix="/formations", tags=["formations"])
FormationBody = Annotated[FormationIn, Body(examples=[{
    "format": "showlab-formation", "version": 1, "name": "pair",
    "points": [[0, 0, 10], [2, 0, 10]], "colors": [[255, 0, 0], [0, 0, 255]]}])]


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
    return FormationOut.model_validate(own_formation(db, user, formation_id))


@router.delete("/{formation_id}", status_code=status.HTTP_204_NO_CONTENT,
               responses={401: {}, 404: {}})
def delete_formation(formation_id: ObjectId, user: CurrentUser, db: Db) -> Response:
    db.delete(own_formation(db, user, formation_id))
    return Response(status_code=status.HTTP_204_NO_CONTENT)


class RenameIn(BaseModel):
    model_config = ConfigDict(extra="forbid")

    name: str = Field(min_length=1, max_length=200)


@router.patch("/{formation_id}", response_model=FormationSummary,
              responses={401: {}, 404: {}, 422: {}})
def patch_formation(formation_id: ObjectId, body: RenameIn, user: CurrentUser,
                    db: Db) -> FormationSummary:
    """Rename a formation (its points stay)."""
    row = own_formation(db, user, formation_id)
    rename_formation(row, body.name)
    db.flush()
    return FormationSummary.model_validate(row)


def _download(row: Formation, text: str, media: str, ext: str) -> Response:
    stem = "".join(c if c.isalnum() or c in "-_" else "_" for c in row.name)[:60] or "formation"
    return Response(text, media_type=media, headers={
        "Content-Disposition": f'attachment; filename="{stem}.{ext}"'})


@router.get("/{formation_id}/export.json", response_class=Response,
            responses={200: {"content": {"application/json": {}}}, 401: {}, 404: {}})
def export_json(formation_id: ObjectId, user: CurrentUser, db: Db) -> Response:
    """The formation JSON file (``showlab plan`` and ``planner.io.load_formation`` read it)."""
    row = own_formation(db, user, formation_id)
    return _download(row, json.dumps(row.data), "application/json", "json")


@router.get("/{formation_id}/export.csv", response_class=Response,
            responses={200: {"content": {"text/csv": {}}}, 401: {}, 404: {}})
def export_csv(formation_id: ObjectId, user: CurrentUser, db: Db) -> Response:
    """One row per drone, ``x,y,z,r,g,b`` (metres, 0..255), under a header row (the studio's
    CSV upload and ``showlab formation csv`` read it back)."""
    row = own_formation(db, user, formation_id)
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["x", "y", "z", "r", "g", "b"])
    for (x, y, z), (r, g, b) in zip(row.data["points"], row.data["colors"], strict=True):
        writer.writerow([f"{x:.6g}", f"{y:.6g}", f"{z:.6g}", r, g, b])
    return _download(row, out.getvalue(), "text/csv", "csv")


class ProblemOut(BaseModel):
    drone: int
    nearest: int = Field(description="its nearest neighbour, closer than the spacing")
    distance_m: float


class PreviewOut(BaseModel):
    ok: bool = Field(description="the formation keeps its spacing (it can be saved)")
    name: str | None
    points: list[tuple[float, float, float]] = Field(description="metres, x east, y north, "
                                                     "z up; for ok false a relaxed layout")
    colors: list[tuple[int, int, int]]
    problems: list[ProblemOut] = Field(description="the drones at fault (ok false)")
    message: str | None = Field(description="the generator's message (ok false)")
    largest_n: int | None = Field(description="most drones that fit at this size (ok false)")
    min_spacing_m: float | None


@router.post("/preview", response_model=PreviewOut, responses={401: {}, 422: {}})
def post_preview(params: Annotated[GeneratorParams, Body()], user: CurrentUser,
                 state: State) -> PreviewOut:
    """Run a generator on these parameters (nothing is stored): the points and colours, or
    the drones too close together and why."""
    source = None
    if params.kind in UPLOADED:
        source = uploads.find(state.settings.data_dir, user.id, UPLOADED[params.kind],
                              params.upload)
        if source is None:
            raise _invalid("upload", f"no {UPLOADED[params.kind]} upload {params.upload}; "
                           "upload the file again")
    try:
        made = preview(params, source)
    except ParamError as exc:
        raise _invalid(exc.field, str(exc)) from None
    f = made.formation
    return PreviewOut(
        ok=made.ok, name=f.name if f else None, points=f.points.tolist() if f else [],
        colors=f.colors.tolist() if f else [],
        problems=[ProblemOut(drone=p.drone, nearest=p.nearest, distance_m=p.distance_m)
                  for p in made.problems],
        message=made.message, largest_n=made.largest_n,
        min_spacing_m=f.min_spacing()[0] if f and len(f) > 1 else None)


def _invalid(field: str, message: str) -> RequestValidationError:
    """A 422 ``invalid_request`` naming ``field`` of the body, like pydantic's own."""
    return RequestValidationError([{"loc": ("body", field), "msg": message,
                                    "type": "value_error"}])


class UploadOut(BaseModel):
    id: str = Field(description="what a generator's upload parameter names")
    kind: str
    filename: str
    size_bytes: int
    description: str


@router.post("/uploads", response_model=UploadOut, status_code=status.HTTP_201_CREATED,
             responses={401: {}, 413: {}, 422: {}})
async def post_upload(kind: Annotated[Literal["image", "mesh", "csv"], Form()],
                      file: Annotated[UploadFile, File()], user: CurrentUser,
                      state: State) -> UploadOut:
    """Keep an image (PNG, JPEG, GIF, BMP, WebP; 2 MiB, 16 megapixels), a mesh (OBJ, STL,
    GLB, PLY, OFF; 3 MiB) or a CSV of points (x,y,z[,r,g,b]; 1 MiB) for the studio's image,
    mesh and csv generators. It is read in full first: a file the planner cannot read is
    refused (422, its reason) and nothing is kept."""
    limit = uploads.KINDS[kind].max_bytes
    data = await file.read(limit + 1)
    made = await run_in_threadpool(uploads.store, state.settings.data_dir, user.id, kind,
                                   file.filename or "upload", data)
    return UploadOut(id=made.id, kind=made.kind, filename=made.filename,
                     size_bytes=made.size_bytes, description=made.description)
