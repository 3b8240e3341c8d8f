"""The gradebook page, ``GET /courses/{id}/gradebook``: one row per student, one column per
assignment (``server.accounts.gradebook``: the best or the latest finished submission, as each
assignment's ``score_policy`` says, or ``?policy=best|latest`` for every column), each cell
its score with the late penalty and the manual adjustment shown beside it, and a link to the
counted run's staff page.

Sorting (``?sort=student|section|total|<assignment id>``, ``?dir=asc|desc``) and filtering
(``?q=`` in the username, name or section; ``?section=``) happen on the server, so the plain
table works without JavaScript; ``web/static/staff/gradebook.js`` does the same at once in
the browser. The CSV exports are the API's (``/api/v1/courses/{id}/gradebook.csv``, Canvas
or ``format=moodle``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Literal

from fastapi import APIRouter, Query, Request
from fastapi.responses import HTMLResponse

from server.accounts.gradebook import Entry, Gradebook, build_gradebook
from server.api.deps import Db, ObjectId
from server.db.models import User
from server.pages.session import PageUser
from server.pages.staff_access import staff_course
from server.pages.templating import render

router = APIRouter()


@dataclass(frozen=True)
class Row:
    user: User
    section: str
    cells: list[Entry | None]

    @property
    def total(self) -> float:
        return sum(e.score for e in self.cells if e is not None)


def rows_of(book: Gradebook) -> list[Row]:
    return [Row(u, section, [book.entries.get((u.id, a.id)) for a in book.assignments])
            for u, section in book.students]


def matches(row: Row, q: str, section: str) -> bool:
    """Whether ``row`` passes the filter: ``q`` in its username, name or section (any case),
    and its section equal to ``section`` when one is chosen."""
    text = f"{row.user.username} {row.user.display_name} {row.section}".lower()
    return q.lower() in text and (not section or row.section == section)


def sort_key(book: Gradebook, sort: str):  # noqa: ANN201 - a key function
    """The sort key of column ``sort``; an empty cell is lower than every score."""
    columns = {str(a.id): k for k, a in enumerate(book.assignments)}
    if sort in columns:
        k = columns[sort]
        return lambda r: (r.cells[k] is not None, r.cells[k].score if r.cells[k] else 0.0)
    if sort == "section":
        return lambda r: (r.section, r.user.username)
    if sort == "total":
        return lambda r: r.total
    return lambda r: r.user.username


@router.get("/courses/{course_id}/gradebook", response_class=HTMLResponse)
def gradebook_page(course_id: ObjectId, request: Request, db: Db, user: PageUser,
                   policy: Literal["", "best", "latest"] = "",
                   q: Annotated[str, Query(max_length=100)] = "",
                   section: Annotated[str, Query(max_length=100)] = "",
                   sort: Annotated[str, Query(max_length=20)] = "student",
                   dir: Literal["asc", "desc"] = "asc") -> HTMLResponse:  # noqa: A002
    course, _ = staff_course(db, user, course_id)
    book = build_gradebook(db, course, policy or None)
    every = rows_of(book)
    shown = sorted((r for r in every if matches(r, q, section)), key=sort_key(book, sort),
                   reverse=dir == "desc")
    return render(request, "staff/gradebook.html", nav="course", course=course, book=book,
                  rows=shown, total_rows=len(every), policy=policy, q=q, section=section,
                  sort=sort, dir=dir, sections=sorted({r.section for r in every if r.section}),
                  max_total=sum(a.max_score for a in book.assignments))
