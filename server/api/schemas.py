"""The API's pydantic models at the edge (requests and responses). Timestamps are ISO 8601
UTC; ids are integers."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any, Generic, Literal, TypeVar

from pydantic import AwareDatetime, BaseModel, ConfigDict, Field

from server.accounts.tokens import MAX_LIFETIME_DAYS


class Out(BaseModel):
    model_config = ConfigDict(from_attributes=True)


class In(BaseModel):
    """A request body: unknown fields are refused (a misspelt field is an error, not ignored)."""

    model_config = ConfigDict(extra="forbid")


T = TypeVar("T")


class Page(BaseModel, Generic[T]):
    """One page of a list: ``items`` from ``offset``, at most ``limit``, of ``total``."""

    items: list[T]
    total: int
    offset: int
    limit: int


class LoginIn(In):
    username: str = Field(min_length=1, max_length=64)
    password: str = Field(min_length=1, max_length=1024)


class MembershipOut(BaseModel):
    course_id: int
    code: str
    title: str
    role: str


class MeOut(Out):
    id: int
    username: str
    display_name: str
    email: str | None
    role: str
    courses: list[MembershipOut]


class LoginOut(BaseModel):
    user: MeOut
    csrf_token: str = Field(description="send it in the X-CSRF-Token header of unsafe requests")
    expires_at: datetime


class TokenIn(In):
    name: str = Field(min_length=1, max_length=100)
    lifetime_days: int | None = Field(default=None, ge=1, le=MAX_LIFETIME_DAYS,
                                      description="default: the server's (90 days)")


class TokenOut(Out):
    id: int
    name: str
    prefix: str
    created_at: datetime
    expires_at: datetime
    last_used_at: datetime | None
    revoked_at: datetime | None


class TokenCreatedOut(BaseModel):
    token: TokenOut
    secret: str = Field(description="the token itself: shown this once, never again")


class CourseOut(Out):
    id: int
    code: str
    title: str
    term: str
    role: str | None = Field(description="your role in it (null: an admin who is no member)")


class MemberOut(BaseModel):
    user_id: int
    username: str
    display_name: str
    role: str
    section: str


Coordinate = Annotated[float, Field(allow_inf_nan=False)]
Channel = Annotated[int, Field(ge=0, le=255)]


class FormationIn(In):
    """The planner's formation JSON: ``points`` (N,3) metres, x east, y north, z up;
    ``colors`` (N,3) 0..255, one per point."""

    format: Literal["showlab-formation"] = "showlab-formation"
    version: Literal[1] = 1
    name: str = Field(default="formation", min_length=1, max_length=200)
    points: list[tuple[Coordinate, Coordinate, Coordinate]] = Field(min_length=1)
    colors: list[tuple[Channel, Channel, Channel]] = Field(min_length=1)


class FormationSummary(Out):
    id: int
    name: str
    n_points: int
    created_at: datetime


class FormationOut(FormationSummary):
    data: dict[str, Any] = Field(description="the planner's formation JSON")


class HealthOut(BaseModel):
    status: str
    database: str
    revision: str | None


Fraction = Annotated[float, Field(ge=0.0, le=1.0)]


class AssignmentPolicyIn(In):
    """What an instructor sets on a course assignment (every field optional in a PATCH).
    Fractions are of the score (0.1 = 10 %); timestamps ISO 8601 with a zone."""

    title: str | None = Field(default=None, min_length=1, max_length=200)
    release_at: datetime | None = Field(default=None, description="students see it from then")
    due_at: datetime | None = None
    late_penalty_per_day: Fraction | None = None
    late_penalty_cap: Fraction | None = Field(default=None, description="largest penalty")
    submission_limit: int | None = Field(default=None, ge=1, le=10_000)
    submission_period_s: int | None = Field(
        default=None, ge=60, le=366 * 86400,
        description="the limit counts per this many seconds (null: the whole assignment)")
    published: bool | None = Field(default=None, description="students see it (when released)")
    score_policy: Literal["best", "latest"] | None = Field(
        default=None, description="which finished submission the gradebook counts")
    scores_published: bool | None = Field(
        default=None, description="students see hidden-test scores (after the due date)")


class AssignmentCreateIn(AssignmentPolicyIn):
    slug: str = Field(min_length=1, max_length=100,
                      description="the assignment folder (GET /courses/{id}/assignments "
                      "lists the loaded ones to staff under 'available')")


class AssignmentSummary(Out):
    id: int
    course_id: int
    slug: str
    title: str
    summary: str
    max_score: float
    release_at: datetime | None
    due_at: datetime | None
    late_penalty_per_day: float
    late_penalty_cap: float
    submission_limit: int | None
    submission_period_s: int | None
    published: bool
    scores_published: bool
    score_policy: str = Field(description="the gradebook counts the best or the latest "
                                          "finished submission")


class AssignmentList(Page[AssignmentSummary]):
    available: list[str] | None = Field(
        description="assignment folders the server loaded (staff only; null for students)")


class ScenarioOut(BaseModel):
    name: str
    kind: str
    seed: int
    link: dict[str, Any] | None = None
    disturbances: dict[str, Any] | None = None


class AssignmentOut(AssignmentSummary):
    readme: str = Field(description="the assignment's README.md (Markdown)")
    drones: int
    constraints: dict[str, Any]
    rubric: list[dict[str, Any]]
    scenarios: list[ScenarioOut] = Field(
        description="students: the validation scenarios only; staff: all")


class ScriptIn(In):
    script: str = Field(description="the Python script's text (UTF-8)")


class SpecIn(In):
    spec: dict[str, Any] = Field(
        description="the whole spec as GET /assignments/{id}/spec gives it (the fields of "
        "assignment.yaml: drones, start, target, constraints, scenarios, rubric, ...)")


class SpecOut(Out):
    assignment_id: int
    source: Literal["course", "folder"] = Field(
        description="course: edited for this course (the editor or PUT); folder: the "
        "published assignment.yaml")
    spec: dict[str, Any] = Field(description="the spec new submissions are graded with")
    sha256: str = Field(description="its SHA-256 (what each run is stamped with)")
    max_score: float
    saved_at: datetime | None = Field(description="when the edit was saved (null: folder)")
    saved_by: str | None
    graded_submissions: int = Field(
        description="submissions graded so far: their runs keep their scores until a regrade "
        "(POST /assignments/{id}/regrade)")


class AdjustmentIn(In):
    points: float = Field(allow_inf_nan=False, description="added to the score (may be < 0)")
    comment: str = Field(min_length=1, max_length=2000, description="why (students see it)")


class AdjustmentOut(Out):
    id: int
    submission_id: int
    points: float
    comment: str
    author_id: int | None = Field(description="who made it (null: a deleted user)")
    author: str | None = Field(description="their username")
    created_at: datetime


class ExtensionIn(In):
    user: Annotated[int, Field(ge=1, le=2**31 - 1)] | Annotated[
        str, Field(min_length=1, max_length=100)] = Field(
        description="the student: user id or username")
    due_at: AwareDatetime = Field(description="their own due date (ISO 8601 with a zone)")


class ExtensionOut(Out):
    id: int
    assignment_id: int
    user_id: int
    username: str
    due_at: datetime
    granted_by_id: int | None
    created_at: datetime


class JobOut(Out):
    id: int
    kind: str
    status: str = Field(description="running, or done once every run finished")
    assignment_id: int | None
    submission_id: int | None
    total: int = Field(description="runs queued by the job")
    done: int = Field(description="of them finished (whatever the outcome)")
    failed: int = Field(description="of them that could not be graded")
    runs: list[int]
    created_at: datetime
    finished_at: datetime | None


class RunSummary(Out):
    id: int
    scenario: str
    visibility: str
    status: str
    score: float | None = Field(description="null until graded, or while hidden")
    max_score: float | None


class SubmissionOut(Out):
    id: int
    assignment_id: int
    user_id: int
    version: int
    sha256: str
    submitted_at: datetime
    late: bool
    late_days: int
    kind: Literal["graded", "live"] = Field(
        description="graded: uploaded for grading (a script, or a show's generated script), "
        "counted in the gradebook and the submission limit; live: a kept live session's "
        "flight, practice only")
    status: str = Field(description="queued, running, or done once every run finished")
    score: float | None = Field(
        description="mean over the counted scenarios after the late penalty and adjustments; "
        "null until every run finished, or while hidden")
    raw_score: float | None = Field(description="before the late penalty and adjustments")
    max_score: float
    runs: list[RunSummary] = Field(description="the runs that count (the latest batch)")
    history: list[RunSummary] = Field(
        description="earlier runs, replaced by a regrade (they no longer count)")
    adjustments: list[AdjustmentOut] | None = Field(
        description="manual adjustments (in the score); null for a student until the "
        "score shows")


class CriterionOut(BaseModel):
    name: str
    points: float
    max_points: float
    passed: bool
    value: Any = None
    message: str


class RunOut(Out):
    id: int
    submission_id: int
    scenario: str
    visibility: str
    status: str
    attempts: int
    queued_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    score: float | None
    max_score: float | None
    criteria: list[CriterionOut] | None = Field(description="null while hidden or not graded")
    report: dict[str, Any] | None = Field(description="planner.report JSON; null while hidden")
    target: dict[str, Any] | None = Field(
        None, description="how the show met the assignment's target formation (reached, "
                          "first_s, hold_s, visited, worst_gap_m, after_start); null while "
                          "hidden, not graded, or graded before runs kept it")
    failure_reason: str | None = Field(description="why the script or the run failed")
    hidden: bool = Field(description="a test scenario whose details you may not see")


class GradebookColumn(BaseModel):
    id: int
    slug: str
    title: str
    max_score: float
    score_policy: Literal["best", "latest"] = Field(description="what this column counts")


class GradeCell(BaseModel):
    score: float = Field(description="after the late penalty and manual adjustments")
    submission_id: int
    version: int
    late_days: int


class GradebookRow(BaseModel):
    user_id: int
    username: str
    display_name: str
    section: str
    scores: dict[str, GradeCell | None] = Field(description="by assignment id")


class GradebookOut(BaseModel):
    policy: Literal["best", "latest"] | None = Field(
        description="the ?policy= asked for every column; null: each assignment's own")
    assignments: list[GradebookColumn]
    students: list[GradebookRow]
