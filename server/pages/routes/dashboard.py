"""``GET /dashboard``: my courses with their assignments (release and due dates, my best
score, submissions left) and my recent runs."""

from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse

from server.api.deps import Db
from server.pages.session import PageUser
from server.pages.student import courses, recent_runs
from server.pages.templating import render

router = APIRouter()


@router.get("/dashboard", response_class=HTMLResponse)
def dashboard(request: Request, db: Db, user: PageUser) -> HTMLResponse:
    return render(request, "dashboard.html", nav="dashboard", courses=courses(db, user),
                  recent=recent_runs(db, user))
