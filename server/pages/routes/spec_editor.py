"""``POST /assignments/{id}/spec`` (the editor's spec form: formations, constraints, scenarios,
rubric) and ``POST /assignments/{id}/spec/reset`` (back to the published ``assignment.yaml``),
for the course's instructors and admins (a TA gets 403).

The form is read by :class:`server.pages.spec_form.SpecForm` and saved by
:func:`server.assignments.overrides.save_spec`, which validates it as the YAML is validated:
on any problem the page comes back (422) with each message next to its field, what was typed
kept, and nothing stored. After a change, the message says that the submissions graded
before keep their scores until a regrade (the editor offers the assignment regrade).
"""

from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import RedirectResponse, Response

from server.accounts.access import require_editor
from server.api.deps import Db, ObjectId, State
from server.assignments.overrides import SpecProblems, reset_spec, save_spec, spec_status
from server.pages.flash import flash
from server.pages.forms import FormErrors
from server.pages.routes.assignment_editor import CONSTRAINT_KEYS, editor_context, form_values
from server.pages.session import CheckedForm, PageUser
from server.pages.spec_form import SpecForm
from server.pages.staff_access import staff_assignment
from server.pages.templating import render

router = APIRouter()


def saved(request: Request, row_id: int, text: str, graded: int) -> Response:
    """Back to the editor with ``text``, and what a change means for graded submissions."""
    if graded:
        text += (f" New submissions are graded with it; the {graded} submission"
                 f"{'s' if graded != 1 else ''} graded before keep their scores until you "
                 "regrade the assignment (below).")
    response = RedirectResponse(f"/assignments/{row_id}/edit#spec", status_code=303)
    flash(request, response, "success", text)
    return response


@router.post("/assignments/{assignment_id}/spec", response_model=None)
def spec_save(assignment_id: ObjectId, request: Request, state: State, db: Db,
              user: PageUser, form: CheckedForm) -> Response:
    row, role = staff_assignment(db, user, assignment_id)
    require_editor(user, role)
    posted = SpecForm(form, row.spec, CONSTRAINT_KEYS)
    if not posted.errors:
        try:
            changed = save_spec(db, state.catalogue, row, posted.doc, user)
        except SpecProblems as exc:
            posted.add_problems(exc.problems)
        else:
            if not changed:
                return saved(request, row.id, "Nothing changed in the spec.", 0)
            return saved(request, row.id, "Saved the spec for this course.",
                         spec_status(db, row).submissions)
    posted.errors.add(None, "The spec was not saved: correct the fields marked below.")
    return render(request, "staff/edit.html", status=422, **editor_context(
        state, db, row, role, user, form_values(row), FormErrors(), posted.values,
        posted.errors))


@router.post("/assignments/{assignment_id}/spec/reset", response_model=None)
def spec_reset(assignment_id: ObjectId, request: Request, state: State, db: Db,
               user: PageUser, form: CheckedForm) -> Response:
    row, role = staff_assignment(db, user, assignment_id)
    require_editor(user, role)
    if not reset_spec(db, state.catalogue, row, user):
        return saved(request, row.id, "The spec already is the published YAML's.", 0)
    return saved(request, row.id, "The spec is the published assignment.yaml's again.",
                 spec_status(db, row).submissions)
