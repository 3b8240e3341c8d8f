"""The course page for its instructors and TAs: ``GET /courses/{id}`` (students with their
sections, the sections, the assignments with their dates and extensions),
``POST /courses/{id}/roster`` (a Canvas CSV upload: every bad row listed with its line and
nothing imported, or all of it imported), ``POST /courses/{id}/extensions`` (one student's
own due date) and ``POST /courses/{id}/extensions/{ext}/withdraw``.

Everyone else gets the 404 page (:mod:`server.pages.staff_access`).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse, RedirectResponse, Response
from sqlalchemy import select
from sqlalchemy.orm import Session as DbSession
from starlette.datastructures import UploadFile

from server.accounts.extensions import course_student, extensions_of
from server.accounts.roster import ImportedStudent, read_roster
from server.accounts.staff_actions import grant_extension, import_students, withdraw_extension
from server.api.deps import Db, ObjectId, State
from server.db.models import Assignment, Course, CourseRole, Enrolment, Extension, User
from server.errors import InvalidInput, NotFound
from server.pages.flash import flash
from server.pages.forms import FormErrors, text_field
from server.pages.session import CheckedForm, PageUser
from server.pages.staff_access import staff_course
from server.pages.staff_forms import date_field
from server.pages.templating import render

router = APIRouter()
#: The largest roster file read (bytes); a Canvas export of 2000 students is about 300 kB.
MAX_ROSTER_BYTES = 2 * 1024 * 1024
NO_SECTION = "(no section)"


@dataclass(frozen=True)
class Member:
    user: User
    role: CourseRole
    section: str


def members(db: DbSession, course: Course) -> list[Member]:
    """Everyone in the course: staff first, then students, each by username."""
    found = db.execute(select(Enrolment, User).join(User).where(Enrolment.course_id == course.id)
                       .order_by(Enrolment.role != CourseRole.INSTRUCTOR,
                                 Enrolment.role != CourseRole.TA, User.username)).all()
    return [Member(u, e.role, e.section) for e, u in found]


def course_context(db: DbSession, course: Course, role: CourseRole | None) -> dict:
    people = members(db, course)
    students = [m for m in people if m.role == CourseRole.STUDENT]
    rows = db.scalars(select(Assignment).where(Assignment.course_id == course.id)
                      .order_by(Assignment.due_at.is_(None), Assignment.due_at,
                                Assignment.id)).all()
    sections = Counter(m.section or NO_SECTION for m in students)
    return dict(nav="course", course=course, role=role, staff_people=[
        m for m in people if m.role != CourseRole.STUDENT], students=students,
        sections=sorted(sections.items()),
        assignments=rows, extensions=[(a, e, u) for a in rows for e, u in extensions_of(db, a)],
        roster_errors=FormErrors(), problems=[], imported=None,
        extension_errors=FormErrors(), extension_form={})


@router.get("/courses/{course_id}", response_class=HTMLResponse)
def course_page(course_id: ObjectId, request: Request, db: Db, user: PageUser) -> HTMLResponse:
    course, role = staff_course(db, user, course_id)
    return render(request, "staff/course.html", **course_context(db, course, role))


async def _roster_text(form, errors: FormErrors) -> str | None:  # noqa: ANN001
    upload = form.get("roster")
    if not isinstance(upload, UploadFile) or not upload.filename:
        errors.add("roster", "choose the CSV file Canvas exported (Grades → Export)")
        return None
    if not upload.filename.lower().endswith(".csv"):
        errors.add("roster", f"“{upload.filename}” is not a CSV file: export the gradebook "
                             "from Canvas as CSV")
        return None
    data = await upload.read(MAX_ROSTER_BYTES + 1)
    if len(data) > MAX_ROSTER_BYTES:
        errors.add("roster", f"the file is larger than {MAX_ROSTER_BYTES // 1024 // 1024} MiB")
        return None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        errors.add("roster", "the file is not UTF-8 text: export it from Canvas again as CSV")
        return None


@router.post("/courses/{course_id}/roster", response_class=HTMLResponse)
async def roster_import(course_id: ObjectId, request: Request, state: State, db: Db,
                        user: PageUser, form: CheckedForm) -> HTMLResponse:
    """Import every row, or none: the answer lists each bad row with its line, or the
    students imported (with the new accounts' passwords, shown on this answer only)."""
    course, role = staff_course(db, user, course_id)
    errors = FormErrors()
    text = await _roster_text(form, errors)
    problems: list[tuple[int, str]] = []
    imported: list[ImportedStudent] | None = None
    if text is not None:
        try:
            rows, problems = read_roster(text)
        except InvalidInput as exc:
            errors.add("roster", exc.message)
        else:
            if problems:
                errors.add("roster", f"{len(problems)} row(s) have a problem, listed below; "
                                     "nothing was imported. Fix them and upload the file again")
            elif not rows:
                errors.add("roster", "the file has no student rows")
            else:
                imported = import_students(db, state.hasher, course, rows, user,
                                           make_passwords=form.get("passwords") == "on")
    ctx = course_context(db, course, role)
    ctx.update(roster_errors=errors, problems=problems, imported=imported)
    return render(request, "staff/course.html", status=422 if errors else 200, **ctx)


def _course_assignment(db: DbSession, course: Course, raw: str, errors: FormErrors
                       ) -> Assignment | None:
    row = db.get(Assignment, int(raw)) if raw.isdigit() else None
    if row is None or row.course_id != course.id:
        errors.add("assignment", "choose one of this course's assignments")
        return None
    return row


@router.post("/courses/{course_id}/extensions", response_model=None)
def extension_grant(course_id: ObjectId, request: Request, db: Db, user: PageUser,
                    form: CheckedForm) -> Response:
    course, role = staff_course(db, user, course_id)
    errors = FormErrors()
    row = _course_assignment(db, course, text_field(form, "assignment", errors), errors)
    name = text_field(form, "student", errors, "give the student's username", max_length=64)
    due_at = date_field(form, "due_at", errors, "give the student's new due date (UTC)")
    student = None
    if row is not None and name:
        try:
            student = course_student(db, row, name)
        except InvalidInput:
            errors.add("student", f"“{name}” is not a student of this course")
    if not errors and row is not None and student is not None and due_at is not None:
        grant_extension(db, row, student, due_at, user)
        response = RedirectResponse(f"/courses/{course.id}#extensions", status_code=303)
        flash(request, response, "success",
              f"{student.username} now has until {due_at:%Y-%m-%d %H:%M} UTC for {row.title}.")
        return response
    ctx = course_context(db, course, role)
    ctx.update(extension_errors=errors, extension_form={k: form.get(k) for k in
                                                        ("assignment", "student", "due_at")})
    return render(request, "staff/course.html", status=422, **ctx)


@router.post("/courses/{course_id}/extensions/{extension_id}/withdraw")
def extension_withdraw(course_id: ObjectId, extension_id: ObjectId, request: Request, db: Db,
                       user: PageUser, form: CheckedForm) -> RedirectResponse:
    course, _ = staff_course(db, user, course_id)
    ext = db.get(Extension, extension_id)
    row = db.get(Assignment, ext.assignment_id) if ext else None
    if row is None or row.course_id != course.id:
        raise NotFound(f"no extension {extension_id} in this course")
    withdraw_extension(db, row, extension_id, user)
    response = RedirectResponse(f"/courses/{course.id}#extensions", status_code=303)
    flash(request, response, "success", f"Extension withdrawn: {row.title}'s due date holds again.")
    return response
