"""The grading report of an assignment for its staff: ``GET /assignments/{id}/report``
(counts, histograms as inline SVG, the most common failure reasons, the similarity pairs
above ``?threshold=``, the per-student table; printable: ``staff/print.css``) and
``GET /assignments/{id}/report.csv`` (the per-student table). Each student's counted
submission is the gradebook's: the best or the latest, as the assignment's ``score_policy``
says. Data: :mod:`server.pages.grading_report`.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, Request
from fastapi.responses import HTMLResponse, Response
from markupsafe import Markup

from server.accounts.assignments import catalogue_entry
from server.api.deps import Db, ObjectId, State
from server.db.base import utcnow
from server.db.models import Course
from server.pages.grading_report import (
    DEFAULT_THRESHOLD,
    Report,
    build_report,
    report_csv,
    similar_pairs,
)
from server.pages.histogram import histogram
from server.pages.plots import Mark
from server.pages.session import PageUser
from server.pages.staff_access import staff_assignment
from server.pages.templating import render

router = APIRouter()
Threshold = Annotated[float, Query(ge=0.0, le=1.0)]


def charts(report: Report) -> list[tuple[str, Markup]]:
    """(heading, histogram) of the score and of the key figures of the counted runs."""
    graded = report.graded
    lines = [s for s in graded if s.max_p_coll is not None]
    c = report.assignment.spec["constraints"]
    named = [
        ("Score", dict(values=[s.entry.score for s in graded], x_label="points", lo=0.0,
                       hi=report.assignment.max_score)),
        ("Max P(collision), log axis", dict(
            values=[s.max_p_coll for s in lines], x_label="max P_coll", log=True,
            mark=Mark(report.epsilon, f"ε {report.epsilon:.0e}", "danger"))),
        ("Min separation", dict(values=[s.min_separation_m for s in lines], x_label="metres",
                                mark=Mark(c["d_safe_m"], f"d_safe {c['d_safe_m']:g} m",
                                          "danger"))),
        ("Makespan", dict(values=[s.makespan_m for s in lines],
                          x_label="metres (longest path)")),
    ]
    return [(title, histogram(title, **kw)) for title, kw in named]


@router.get("/assignments/{assignment_id}/report", response_class=HTMLResponse)
def report_page(assignment_id: ObjectId, request: Request, state: State, db: Db,
                user: PageUser,
                threshold: Threshold = DEFAULT_THRESHOLD) -> HTMLResponse:
    row, _ = staff_assignment(db, user, assignment_id)
    report = build_report(db, db.get(Course, row.course_id), row)
    starter = catalogue_entry(state.catalogue, row.slug).read("starter.py") \
        if row.slug in state.catalogue.assignments else ""
    return render(request, "staff/report.html", nav="course", row=row, report=report,
                  charts=charts(report), threshold=threshold,
                  pairs=similar_pairs(db, row, starter, threshold), generated=utcnow())


@router.get("/assignments/{assignment_id}/report.csv", response_class=Response)
def report_download(assignment_id: ObjectId, db: Db, user: PageUser) -> Response:
    row, _ = staff_assignment(db, user, assignment_id)
    report = build_report(db, db.get(Course, row.course_id), row)
    return Response(report_csv(report), media_type="text/csv; charset=utf-8", headers={
        "Content-Disposition": f'attachment; filename="{row.slug}-{row.id}-report.csv"'})
