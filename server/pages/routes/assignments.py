"""``GET /assignments/{id}`` (README, constraints, scenarios, starter, "fly from my laptop",
submit form, my history), ``POST /assignments/{id}/submissions`` (upload or paste) and
``POST /assignments/{id}/tokens`` (a personal API token, shown once on the page it returns).

A refused submission (no script, not a ``.py`` file, too large, not UTF-8, not Python, the
limit used up) re-renders the page with the message next to the field, what was pasted kept,
and nothing stored.
"""

from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse, RedirectResponse, Response
from sqlalchemy.orm import Session as DbSession
from starlette.datastructures import UploadFile

from server.accounts.assignments import visible_assignment
from server.accounts.courses import is_staff
from server.accounts.extensions import due_for
from server.accounts.submissions import create_submission, decode_script
from server.accounts.tokens import create_token
from server.api.deps import Db, ObjectId, State
from server.api.state import ServerState
from server.db.models import Assignment, ScenarioVisibility, User
from server.errors import InvalidInput, LimitReached, TooLarge
from server.pages.flash import flash
from server.pages.forms import FormErrors
from server.pages.markdown import render_markdown
from server.pages.session import CheckedForm, PageUser
from server.pages.student import history, submissions_left
from server.pages.templating import render

router = APIRouter()
#: Constraint fields shown in the table, in order: name -> (label, unit).
CONSTRAINTS = {
    "d_safe_m": ("Safe distance d_safe", "m"), "warning_distance_m": ("Warning distance", "m"),
    "epsilon": ("Collision risk bound ε (max P_coll)", ""), "sigma_m": ("Position error σ", "m"),
    "eta": ("Seed-model cap η", ""), "drone_radius_m": ("Drone radius", "m"),
    "max_speed_horizontal_mps": ("Max horizontal speed", "m/s"),
    "max_speed_up_mps": ("Max climb speed", "m/s"),
    "max_speed_down_mps": ("Max descent speed", "m/s"),
    "max_accel_mps2": ("Max acceleration", "m/s²"),
    "completion_tolerance_m": ("Completion tolerance", "m"),
    "time_limit_s": ("Show time limit", "s"), "wall_limit_s": ("Wall-clock limit per run", "s"),
    "fidelity": ("Simulation fidelity", ""),
}
TOKEN_DAYS = 90


def constraint_rows(spec: dict) -> list[tuple[str, str]]:
    c = spec["constraints"]
    rows = [("Drones", str(spec["drones"]))]
    rows += [(label, f"{c[k]:g} {unit}".strip() if isinstance(c[k], float | int) else str(c[k]))
             for k, (label, unit) in CONSTRAINTS.items() if k in c]
    if "geofence" in c:
        lo, hi = c["geofence"]["min_xyz"], c["geofence"]["max_xyz"]
        rows.append(("Geofence (x, y, z)", " to ".join(
            "(" + ", ".join(f"{v:g}" for v in p) + ") m" for p in (lo, hi))))
    return rows


def assignment_context(request: Request, state: ServerState, db: DbSession, user: User,
                       row: Assignment, role) -> dict:  # noqa: ANN001
    """What ``assignment.html`` shows ``user`` (a form's errors and a new token are added by
    the routes that have them)."""
    staff = is_staff(user, role)
    loaded = state.catalogue.assignments.get(row.slug)
    scenarios = [s for s in row.spec["scenarios"]
                 if staff or s["kind"] == ScenarioVisibility.VALIDATION.value]
    return dict(nav="assignments", row=row, staff=staff,
                readme=render_markdown(loaded.read("README.md")) if loaded else None,
                constraints=constraint_rows(row.spec), scenarios=scenarios,
                hidden_scenarios=len(row.spec["scenarios"]) - len(scenarios),
                due_at=due_for(db, row, user.id), left=submissions_left(db, row, user),
                history=history(db, row, user, staff),
                server_url=str(request.base_url).rstrip("/"),
                max_script_bytes=state.settings.max_script_bytes,
                errors=FormErrors(), source="", new_token=None)


@router.get("/assignments/{assignment_id}", response_class=HTMLResponse)
def assignment_page(assignment_id: ObjectId, request: Request, state: State, db: Db,
                    user: PageUser) -> HTMLResponse:
    row, role = visible_assignment(db, user, assignment_id)
    ctx = assignment_context(request, state, db, user, row, role)
    return render(request, "assignment.html", **ctx)


async def _script_bytes(form, errors: FormErrors) -> tuple[bytes | None, str]:  # noqa: ANN001
    """The submitted bytes (a chosen file wins over the pasted text) and the pasted text;
    None with a message in ``errors`` when there is no usable script."""
    raw = form.get("source")
    pasted = raw if isinstance(raw, str) else ""
    upload = form.get("script")
    if isinstance(upload, UploadFile) and upload.filename:
        if not upload.filename.lower().endswith(".py"):
            errors.add("script", f"“{upload.filename}” is not a Python file: choose a .py file")
            return None, pasted
        return await upload.read(), pasted
    if pasted.strip():
        return pasted.encode(), pasted
    errors.add("script", "choose your .py file, or paste the script below")
    return None, pasted


@router.post("/assignments/{assignment_id}/submissions")
async def submit(assignment_id: ObjectId, request: Request, state: State, db: Db,
                 user: PageUser, form: CheckedForm) -> Response:
    row, role = visible_assignment(db, user, assignment_id)
    errors = FormErrors()
    data, pasted = await _script_bytes(form, errors)
    status = 422
    if data is not None:
        try:
            script = decode_script(data, state.settings.max_script_bytes)
            sub = create_submission(db, row, user, script)
        except (InvalidInput, TooLarge) as exc:
            errors.add("script", exc.message)
            status = exc.status
        except LimitReached as exc:
            errors.add(None, exc.message)
            status = exc.status
        else:
            first = next((r for r in sub.runs if r.visibility == ScenarioVisibility.VALIDATION),
                         sub.runs[0])
            response = RedirectResponse(f"/runs/{first.id}", status_code=303)
            flash(request, response, "success",
                  f"Submitted version {sub.version}: {len(sub.runs)} run(s) queued.")
            return response
    ctx = assignment_context(request, state, db, user, row, role)
    ctx.update(errors=errors, source=pasted)
    return render(request, "assignment.html", status=status, **ctx)


@router.post("/assignments/{assignment_id}/tokens", response_class=HTMLResponse)
def new_token(assignment_id: ObjectId, request: Request, state: State, db: Db,
              user: PageUser, form: CheckedForm) -> HTMLResponse:
    """Make a personal API token and show its secret on this answer only."""
    row, role = visible_assignment(db, user, assignment_id)
    _, secret = create_token(db, user, f"laptop ({row.slug})", TOKEN_DAYS)
    ctx = assignment_context(request, state, db, user, row, role)
    ctx.update(new_token=secret, token_days=TOKEN_DAYS)
    return render(request, "assignment.html", **ctx)
