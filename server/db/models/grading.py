"""Assignments, submissions, grading runs, manual adjustments, extensions and background jobs.

Defined in full now so the runner and grading parts add no surprise tables. Scores are points
(floats); ``max_score`` beside every score. Paths in ``artefacts`` are relative to the data
folder.
"""

from __future__ import annotations

import enum
from datetime import datetime
from typing import Any

from sqlalchemy import ForeignKey, Index, String, Text, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column, relationship

from server.db.base import Base, JSONDoc, UTCDateTime, str_enum, table_args, utcnow


class ScorePolicy(enum.StrEnum):
    """Which of a student's finished submissions counts in the gradebook."""

    BEST = "best"
    LATEST = "latest"


class Assignment(Base):
    """An assignment of a course. ``spec`` is the validated assignment.yaml (scenarios, rubric,
    constraints); the dates and policies below are what instructors edit through the API.

    ``late_penalty_per_day`` and ``late_penalty_cap`` are fractions of the score (0.1 = 10 %).
    ``submission_limit`` submissions per ``submission_period_s`` (None: the whole assignment).
    ``published``: students see it (from ``release_at``); ``scores_published``: students see
    their hidden-test scores. ``score_policy``: which finished submission of a student the
    gradebook counts, the best or the latest.
    """

    __tablename__ = "assignments"
    __table_args__ = table_args(UniqueConstraint("course_id", "slug"))

    id: Mapped[int] = mapped_column(primary_key=True)
    course_id: Mapped[int] = mapped_column(ForeignKey("courses.id", ondelete="CASCADE"))
    slug: Mapped[str] = mapped_column(String(100))
    title: Mapped[str] = mapped_column(String(200))
    summary: Mapped[str] = mapped_column(Text, default="")
    spec: Mapped[dict[str, Any]] = mapped_column(JSONDoc)
    spec_sha256: Mapped[str] = mapped_column(String(64))
    max_score: Mapped[float]
    release_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    due_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    late_penalty_per_day: Mapped[float] = mapped_column(default=0.0)
    late_penalty_cap: Mapped[float] = mapped_column(default=1.0)
    submission_limit: Mapped[int | None]
    submission_period_s: Mapped[int | None]
    published: Mapped[bool] = mapped_column(default=False)
    scores_published: Mapped[bool] = mapped_column(default=False)
    score_policy: Mapped[ScorePolicy] = mapped_column(
        str_enum(ScorePolicy, "score_policy"), default=ScorePolicy.BEST,
        server_default=ScorePolicy.BEST.value)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
    updated_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow, onupdate=utcnow)


class SpecOverride(Base):
    """A course's edit of its assignment's spec (formations, constraints, scenarios, rubric:
    the staff editor's), validated by the same model as ``assignment.yaml``. Kept per
    SHA-256 of the spec document: the assignment's ``spec`` is an edit while its
    ``spec_sha256`` is one of its overrides (``server.assignments.overrides``), and a run
    queued with an edited spec is graded with it even after a later edit or a reset."""

    __tablename__ = "spec_overrides"
    __table_args__ = table_args(UniqueConstraint("assignment_id", "sha256"))

    id: Mapped[int] = mapped_column(primary_key=True)
    assignment_id: Mapped[int] = mapped_column(ForeignKey("assignments.id", ondelete="CASCADE"))
    sha256: Mapped[str] = mapped_column(String(64))
    spec: Mapped[dict[str, Any]] = mapped_column(JSONDoc)
    saved_by_id: Mapped[int | None] = mapped_column(ForeignKey("users.id", ondelete="SET NULL"))
    saved_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)


class Extension(Base):
    """A later due date for one student on one assignment."""

    __tablename__ = "extensions"
    __table_args__ = table_args(UniqueConstraint("assignment_id", "user_id"))

    id: Mapped[int] = mapped_column(primary_key=True)
    assignment_id: Mapped[int] = mapped_column(ForeignKey("assignments.id", ondelete="CASCADE"))
    user_id: Mapped[int] = mapped_column(ForeignKey("users.id", ondelete="CASCADE"))
    due_at: Mapped[datetime] = mapped_column(UTCDateTime)
    granted_by_id: Mapped[int | None] = mapped_column(ForeignKey("users.id", ondelete="SET NULL"))
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)


class SubmissionKind(enum.StrEnum):
    """``graded``: uploaded for grading (counted in the gradebook and against the submission
    limit); ``live``: a kept live session's flight (``server.sessions``), practice only."""

    GRADED = "graded"
    LIVE = "live"


class Submission(Base):
    """One version of a student's script for an assignment (versions count from 1 per student
    and assignment, over both kinds). ``late_days`` is the whole days past the due date (0
    when on time). A ``live`` submission has one run, flown live and stored when it ended."""

    __tablename__ = "submissions"
    __table_args__ = table_args(UniqueConstraint("assignment_id", "user_id", "version"))

    id: Mapped[int] = mapped_column(primary_key=True)
    assignment_id: Mapped[int] = mapped_column(ForeignKey("assignments.id", ondelete="CASCADE"))
    user_id: Mapped[int] = mapped_column(ForeignKey("users.id", ondelete="CASCADE"), index=True)
    version: Mapped[int]
    script: Mapped[str] = mapped_column(Text)
    sha256: Mapped[str] = mapped_column(String(64))
    submitted_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
    late: Mapped[bool] = mapped_column(default=False)
    late_days: Mapped[int] = mapped_column(default=0)
    kind: Mapped[SubmissionKind] = mapped_column(
        str_enum(SubmissionKind, "submission_kind"), default=SubmissionKind.GRADED,
        server_default=SubmissionKind.GRADED.value)

    runs: Mapped[list[Run]] = relationship(back_populates="submission",
                                           cascade="all, delete-orphan")
    adjustments: Mapped[list[Adjustment]] = relationship(back_populates="submission",
                                                         cascade="all, delete-orphan")


class RunStatus(enum.StrEnum):
    """Where a grading run is. ``done`` means graded (the score may be 0); ``failed`` means
    the run could not grade (``failure_reason`` says why)."""

    QUEUED = "queued"
    RUNNING = "running"
    DONE = "done"
    FAILED = "failed"
    TIMED_OUT = "timed_out"
    CANCELLED = "cancelled"


class ScenarioVisibility(enum.StrEnum):
    """``validation``: students see the scenario and its result; ``test``: hidden, only the
    score shows, and only once scores are published after the due date."""

    VALIDATION = "validation"
    TEST = "test"


class Run(Base):
    """One scenario of one submission through the sandbox and the simulator.

    ``criteria`` is the rubric result (a list of {name, points, max_points, message});
    ``target`` how the show met the assignment's target formation (the grader's
    ``TargetResult``: reached, first_s, hold_s, visited, worst_gap_m, after_start);
    ``artefacts`` maps names (recording, report, skybrush, playback, stdout) to paths relative
    to the data folder. ``attempts`` counts starts (a run interrupted by a crash is retried
    once). ``worker`` names who holds a running run, then who graded it.
    """

    __tablename__ = "runs"
    __table_args__ = table_args(Index("ix_runs_status_queued_at", "status", "queued_at"))

    id: Mapped[int] = mapped_column(primary_key=True)
    submission_id: Mapped[int] = mapped_column(ForeignKey("submissions.id", ondelete="CASCADE"),
                                               index=True)
    scenario: Mapped[str] = mapped_column(String(100))
    visibility: Mapped[ScenarioVisibility] = mapped_column(
        str_enum(ScenarioVisibility, "scenario_visibility"))
    status: Mapped[RunStatus] = mapped_column(str_enum(RunStatus, "run_status"),
                                              default=RunStatus.QUEUED)
    attempts: Mapped[int] = mapped_column(default=0)
    worker: Mapped[str | None] = mapped_column(String(200))
    queued_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
    started_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    finished_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    failure_reason: Mapped[str | None] = mapped_column(Text)
    report: Mapped[dict[str, Any] | None] = mapped_column(JSONDoc)
    score: Mapped[float | None]
    max_score: Mapped[float | None]
    criteria: Mapped[list[dict[str, Any]] | None] = mapped_column(JSONDoc)
    target: Mapped[dict[str, Any] | None] = mapped_column(JSONDoc)
    artefacts: Mapped[dict[str, str] | None] = mapped_column(JSONDoc)
    spec_sha256: Mapped[str | None] = mapped_column(String(64))

    submission: Mapped[Submission] = relationship(back_populates="runs")


class Adjustment(Base):
    """A manual score change kept beside the automatic score: who, when, how many points
    (positive or negative) and why."""

    __tablename__ = "adjustments"

    id: Mapped[int] = mapped_column(primary_key=True)
    submission_id: Mapped[int] = mapped_column(ForeignKey("submissions.id", ondelete="CASCADE"),
                                               index=True)
    author_id: Mapped[int | None] = mapped_column(ForeignKey("users.id", ondelete="SET NULL"))
    points: Mapped[float]
    comment: Mapped[str] = mapped_column(Text, default="")
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)

    submission: Mapped[Submission] = relationship(back_populates="adjustments")


class JobStatus(enum.StrEnum):
    """Where a background job (regrade, similarity) is."""

    QUEUED = "queued"
    RUNNING = "running"
    DONE = "done"
    FAILED = "failed"


class Job(Base):
    """A background job with progress: ``kind`` (``regrade``, ``similarity``), its target, and
    ``done`` of ``total`` steps; ``result`` its output (e.g. the similarity pairs)."""

    __tablename__ = "jobs"

    id: Mapped[int] = mapped_column(primary_key=True)
    kind: Mapped[str] = mapped_column(String(32))
    assignment_id: Mapped[int | None] = mapped_column(
        ForeignKey("assignments.id", ondelete="CASCADE"))
    submission_id: Mapped[int | None] = mapped_column(
        ForeignKey("submissions.id", ondelete="CASCADE"))
    requested_by_id: Mapped[int | None] = mapped_column(
        ForeignKey("users.id", ondelete="SET NULL"))
    status: Mapped[JobStatus] = mapped_column(str_enum(JobStatus, "job_status"),
                                              default=JobStatus.QUEUED)
    total: Mapped[int] = mapped_column(default=0)
    done: Mapped[int] = mapped_column(default=0)
    result: Mapped[dict[str, Any] | None] = mapped_column(JSONDoc)
    error: Mapped[str | None] = mapped_column(Text)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
    finished_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
