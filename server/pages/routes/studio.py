"""The formation studio: ``GET /studio`` (the generator form beside the 3D view, and my
formations), ``POST /studio/formations/{id}/rename`` and ``/delete``.

The 3D preview and saving run in the browser (``web/static/studio/studio.js``) against the
JSON API (``POST /api/v1/formations/preview``, ``/uploads``, ``POST /api/v1/formations``);
renaming and deleting are plain forms, so they work without JavaScript too. A refused rename
shows the page again with the message next to the name and changes nothing.
"""

from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse, RedirectResponse, Response
from sqlalchemy import select

from server.api.deps import Db, ObjectId
from server.db.models import Formation, Show, User
from server.errors import InvalidInput
from server.pages.flash import flash
from server.pages.forms import FormErrors, text_field
from server.pages.session import CheckedForm, PageUser
from server.pages.templating import render
from server.shows import uploads
from server.shows.generators import KINDS, MAX_DRONES, SIZE_OF
from server.shows.library import own_formation, rename_formation

router = APIRouter()
#: Most saved formations the studio lists.
LISTED = 200
LABELS = {"grid": "Grid", "grid3d": "Block (3D grid)", "line": "Line", "ring": "Ring",
          "polygon": "Polygon", "star": "Star", "heart": "Heart", "sphere": "Sphere",
          "helix": "Helix", "text": "Text", "image": "Image (upload)",
          "mesh": "3D model (upload)", "csv": "CSV of points (upload)"}
SIZE_LABELS = {"pitch_m": "Pitch", "length_m": "Length", "radius_m": "Radius",
               "height_m": "Height", "width_m": "Width", "size_m": "Longest side"}


def my_formations(db, user: User) -> list[Formation]:  # noqa: ANN001 - a database session
    return list(db.scalars(select(Formation).where(Formation.owner_id == user.id)
                           .order_by(Formation.id.desc()).limit(LISTED)))


def studio_page(request: Request, db, user: User, status: int = 200,  # noqa: ANN001
                errors: FormErrors | None = None, editing: int | None = None,
                typed: str = "") -> HTMLResponse:
    return render(request, "studio/index.html", status=status, nav="studio",
                  formations=my_formations(db, user), kinds=KINDS, labels=LABELS,
                  size_labels={k: SIZE_LABELS[v] for k, v in SIZE_OF.items()},
                  max_drones=MAX_DRONES, upload_limits={k: v.max_bytes
                                                        for k, v in uploads.KINDS.items()},
                  upload_types={k: ",".join(v.extensions) for k, v in uploads.KINDS.items()},
                  errors=errors or FormErrors(), editing=editing, typed=typed)


@router.get("/studio", response_class=HTMLResponse)
def studio(request: Request, db: Db, user: PageUser) -> HTMLResponse:
    return studio_page(request, db, user)


@router.post("/studio/formations/{formation_id}/rename")
def rename(request: Request, formation_id: ObjectId, db: Db, user: PageUser,
           form: CheckedForm) -> Response:
    row = own_formation(db, user, formation_id)
    errors = FormErrors()
    name = text_field(form, "name", errors, "give the formation a name", max_length=200)
    if not errors:
        try:
            rename_formation(row, name)
        except InvalidInput as exc:
            errors.add("name", exc.message)
    if errors:
        return studio_page(request, db, user, status=422, errors=errors, editing=row.id,
                           typed=name)
    response = RedirectResponse("/studio#my-formations", status_code=303)
    flash(request, response, "success", f"Renamed to {row.name!r}.")
    return response


def deleted(request: Request, db, row: Formation | Show, to: str) -> Response:  # noqa: ANN001
    """Delete ``row`` (the user's own) and go back to ``to``, saying so."""
    name = row.name
    db.delete(row)
    response = RedirectResponse(to, status_code=303)
    flash(request, response, "info", f"Deleted {name!r}.")
    return response


@router.post("/studio/formations/{formation_id}/delete")
def delete(request: Request, formation_id: ObjectId, db: Db, user: PageUser,
           form: CheckedForm) -> Response:
    return deleted(request, db, own_formation(db, user, formation_id), "/studio#my-formations")
