"""Every table of the course server (importing this registers them all on ``Base.metadata``)."""

from server.db.models.accounts import ApiToken, LoginAttempt, Session, User, UserRole
from server.db.models.audit import AuditEntry
from server.db.models.content import Formation, Show
from server.db.models.courses import Course, CourseRole, Enrolment
from server.db.models.grading import (
    Adjustment,
    Assignment,
    Extension,
    Job,
    JobStatus,
    Run,
    RunStatus,
    ScenarioVisibility,
    ScorePolicy,
    SpecOverride,
    Submission,
    SubmissionKind,
)

__all__ = [
    "Adjustment", "ApiToken", "Assignment", "AuditEntry", "Course", "CourseRole", "Enrolment",
    "Extension", "Formation", "Job", "JobStatus", "LoginAttempt", "Run", "RunStatus",
    "ScenarioVisibility", "ScorePolicy", "Session", "Show", "SpecOverride", "Submission",
    "SubmissionKind", "User", "UserRole",
]
