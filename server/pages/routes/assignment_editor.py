"""The assignment editor: ``GET /assignments/{id}/edit`` and ``POST`` of its policy form (the
spec form posts to ``server.pages.routes.spec_editor``).

Policies (the course's copy, ``server.accounts.assignments.POLICY_FIELDS``): title, release
and due dates, the late penalty per day and its cap, the submission limit and its period,
which submission counts in the gradebook (best or latest), published, scores published.
Spec (``server.pages.spec_form``): the drone count, the start and target formations, the
constraints, the scenarios and the rubric, from ``assignment.yaml`` unless the course edited
them (``server.assignments.overrides``); the 3D preview draws the formations of the spec the
course grades with.

Form units: the penalty and its cap in percent of the score (stored as fractions), the
period in hours (stored in seconds), dates in UTC; the spec's fields in the spec's own units
(named in each label). Every field is checked on the server with its message next to it;
instructors and admins may save, a TA sees the forms disabled (and gets 403 for a post).
"""

from __future__ import annotations

from typing import Any, get_args

from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse, RedirectResponse, Response
from sqlalchemy.orm import Session as DbSession
from starlette.datastructures import FormData

from server.accounts.access import require_editor
from server.accounts.staff_actions import edit_assignment
from server.api.deps import Db, ObjectId, State
from server.api.state import ServerState
from server.assignments.overrides import course_assignment, spec_status
from server.db.models import Assignment, ScorePolicy
from server.pages.flash import flash
from server.pages.forms import FormErrors, text_field
from server.pages.routes.assignments import CONSTRAINTS
from server.pages.session import CheckedForm, PageUser
from server.pages.spec_form import FORMATIONS, row_count, sources
from server.pages.spec_form import spec_values as form_spec_values
from server.pages.staff_access import may_edit, staff_assignment
from server.pages.staff_forms import checkbox, count_field, date_field, date_input, number_field
from server.pages.templating import render
from server.sim.config import Fidelity

router = APIRouter()
MAX_LIMIT = 1000
SCORE_POLICIES = {p.value for p in ScorePolicy}
MAX_PERIOD_H = 24 * 366
#: The colours of the preview: start formation, target formation (RGB 0..255).
START_RGB, TARGET_RGB = (90, 170, 255), (255, 190, 70)
#: The constraints the spec form edits (all but the geofence, which has its own fields).
CONSTRAINT_KEYS = list(CONSTRAINTS)
FIDELITIES = list(get_args(Fidelity))


def form_values(row: Assignment) -> dict[str, str]:
    """The form's fields as the stored policies fill them."""
    def pct(x: float) -> str:
        return f"{x * 100:g}"
    return dict(title=row.title, release_at=date_input(row.release_at),
                due_at=date_input(row.due_at), late_penalty_per_day=pct(row.late_penalty_per_day),
                late_penalty_cap=pct(row.late_penalty_cap),
                submission_limit="" if row.submission_limit is None else str(row.submission_limit),
                submission_period_h="" if row.submission_period_s is None
                else f"{row.submission_period_s / 3600:g}",
                score_policy=row.score_policy.value, published="on" if row.published else "",
                scores_published="on" if row.scores_published else "")


def read_policy(form: FormData, errors: FormErrors) -> dict[str, Any]:
    """The policy changes the form asks for, each field checked (messages in ``errors``)."""
    title = text_field(form, "title", errors, "give the assignment a title", max_length=200)
    release = date_field(form, "release_at", errors)
    due = date_field(form, "due_at", errors)
    per_day = number_field(form, "late_penalty_per_day", errors, low=0, high=100, empty=0.0)
    cap = number_field(form, "late_penalty_cap", errors, low=0, high=100, empty=100.0)
    limit = count_field(form, "submission_limit", errors, low=1, high=MAX_LIMIT)
    period_h = number_field(form, "submission_period_h", errors, low=1 / 60, high=MAX_PERIOD_H)
    counts = text_field(form, "score_policy", errors, max_length=20)
    if counts not in SCORE_POLICIES:
        errors.add("score_policy", "choose the best or the latest submission")
    if release and due and due < release:
        errors.add("due_at", "the due date is before the release date")
    period_s = None if period_h is None else round(period_h * 3600)
    if period_s is not None and limit is None and not errors.of("submission_limit"):
        errors.add("submission_period_h", "a period needs a submission limit: set both, or "
                                          "clear the period for a limit over the whole assignment")
    return dict(title=title, release_at=release, due_at=due,
                late_penalty_per_day=None if per_day is None else per_day / 100,
                late_penalty_cap=None if cap is None else cap / 100, submission_limit=limit,
                submission_period_s=period_s, score_policy=ScorePolicy(counts)
                if counts in SCORE_POLICIES else None, published=checkbox(form, "published"),
                scores_published=checkbox(form, "scores_published"))


def preview(state: ServerState, row: Assignment) -> dict | None:
    """Start and target points of the course's spec (its edit, or the folder's) for the 3D
    preview (metres, x east y north z up) and their colours, or None when the folder is not
    loaded."""
    loaded = course_assignment(state.catalogue, row)
    if loaded is None:
        return None
    start = loaded.spec.start_points(loaded.folder)
    target = loaded.spec.target_points(loaded.folder)
    return dict(start=start.round(3).tolist(), target=target.round(3).tolist(),
                start_rgb=START_RGB, target_rgb=TARGET_RGB)


def editor_context(state: ServerState, db: DbSession, row: Assignment, role,  # noqa: ANN001
                   user, values: dict, errors: FormErrors,  # noqa: ANN001
                   spec_values: dict | None = None, spec_errors: FormErrors | None = None
                   ) -> dict:
    """What ``staff/edit.html`` shows: both forms (as typed when one is shown again with its
    errors), where the spec comes from, the preview."""
    spec_values = spec_values or form_spec_values(row.spec, CONSTRAINT_KEYS)
    return dict(nav="course", row=row, values=values, errors=errors,
                spec_values=spec_values, spec_errors=spec_errors or FormErrors(),
                editable=may_edit(user, role), constraint_fields=CONSTRAINTS,
                fidelities=FIDELITIES, sources={k: sources(k) for k in FORMATIONS},
                scenario_rows=row_count(spec_values, "scenarios"),
                rubric_rows=row_count(spec_values, "rubric"),
                rubric_total=sum(c["weight"] for c in row.spec["rubric"]),
                spec_status=spec_status(db, row), preview=preview(state, row))


@router.get("/assignments/{assignment_id}/edit", response_class=HTMLResponse)
def editor_page(assignment_id: ObjectId, request: Request, state: State, db: Db,
                user: PageUser) -> HTMLResponse:
    row, role = staff_assignment(db, user, assignment_id)
    return render(request, "staff/edit.html",
                  **editor_context(state, db, row, role, user, form_values(row), FormErrors()))


@router.post("/assignments/{assignment_id}/edit", response_model=None)
def editor_save(assignment_id: ObjectId, request: Request, state: State, db: Db,
                user: PageUser, form: CheckedForm) -> Response:
    row, role = staff_assignment(db, user, assignment_id)
    require_editor(user, role)
    errors = FormErrors()
    changes = read_policy(form, errors)
    if not errors:
        changed = edit_assignment(db, row, changes, user)
        response = RedirectResponse(f"/assignments/{row.id}/edit", status_code=303)
        flash(request, response, "success", f"Saved: {', '.join(sorted(changed))}." if changed
              else "Nothing changed.")
        return response
    values = {k: v for k, v in form.items() if isinstance(v, str)}
    return render(request, "staff/edit.html", status=422,
                  **editor_context(state, db, row, role, user, values, errors))
