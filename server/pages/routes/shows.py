"""The show builder: ``GET /shows`` (my shows and their latest plan), ``GET /shows/new`` and
``GET /shows/{id}`` (the builder), ``POST /shows/{id}/delete``.

The builder runs in the browser (``web/static/shows/builder.js``) on the JSON API: saving
(``POST``/``PUT /api/v1/shows``), planning as a job and polling it, the 3D preview of the
planned flight with its report, the downloads and the submission to an assignment that
accepts shows. The page hands it my formations, the show's document, the planner's methods
and LED effects, and the assignments I may submit a show to.
"""

from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse, Response
from sqlalchemy import select

from planner.leds import EFFECTS
from planner.trajectories.methods import METHODS
from server.api.deps import Db, ObjectId
from server.db.models import Job, Show, User
from server.pages.routes.studio import deleted, my_formations
from server.pages.session import CheckedForm, PageUser
from server.pages.student import courses
from server.pages.templating import render
from server.shows import jobs
from server.shows.library import BUILDER, own_show

router = APIRouter()


def show_assignments(db, user: User) -> list[dict]:  # noqa: ANN001 - a database session
    """The assignments I see whose format accepts shows: id, title, course, drones."""
    return [{"id": a.assignment.id, "title": a.assignment.title, "course": block.course.code,
             "drones": a.assignment.spec.get("drones")}
            for block in courses(db, user) for a in block.assignments
            if "show" in a.assignment.spec.get("accepts", ["script"])]


def builder(request: Request, db, user: User, row: Show | None) -> HTMLResponse:  # noqa: ANN001
    formations = [{"id": f.id, "name": f.name, "n_points": f.n_points}
                  for f in my_formations(db, user)]
    return render(request, "shows/builder.html", nav="shows", show=row,
                  boot={"show_id": row.id if row else None,
                        "spec": row.data["spec"] if row else None,
                        "formations": formations, "methods": list(METHODS),
                        "effects": list(EFFECTS),
                        "assignments": show_assignments(db, user)},
                  formations=formations)


@router.get("/shows", response_class=HTMLResponse)
def shows(request: Request, db: Db, user: PageUser) -> HTMLResponse:
    rows = db.scalars(select(Show).where(Show.owner_id == user.id, Show.kind == BUILDER)
                      .order_by(Show.id.desc())).all()
    latest = {row.id: jobs.refresh(db.get(Job, row.data["job_id"]))
              if row.data.get("job_id") else None for row in rows}
    return render(request, "shows/index.html", nav="shows", shows=rows, latest=latest)


@router.get("/shows/new", response_class=HTMLResponse)
def new_show(request: Request, db: Db, user: PageUser) -> HTMLResponse:
    return builder(request, db, user, None)


@router.get("/shows/{show_id}", response_class=HTMLResponse)
def edit_show(request: Request, show_id: ObjectId, db: Db, user: PageUser) -> HTMLResponse:
    return builder(request, db, user, own_show(db, user, show_id))


@router.post("/shows/{show_id}/delete")
def delete_show(request: Request, show_id: ObjectId, db: Db, user: PageUser,
                form: CheckedForm) -> Response:
    return deleted(request, db, own_show(db, user, show_id), "/shows")
