"""The API's pydantic models at the edge (requests and responses). Timestamps are ISO 8601
UTC; ids are integers."""

from __future__ import annotations

from datetime import datetime
from typing import Any, Generic, TypeVar

from pydantic import BaseModel, ConfigDict, Field


class Out(BaseModel):
    model_config = ConfigDict(from_attributes=True)


T = TypeVar("T")


class Page(BaseModel, Generic[T]):
    """One page of a list: ``items`` from ``offset``, at most ``limit``, of ``total``."""

    items: list[T]
    total: int
    offset: int
    limit: int


class LoginIn(BaseModel):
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


class TokenIn(BaseModel):
    name: str = Field(min_length=1, max_length=100)
    lifetime_days: int | None = Field(default=None, ge=1,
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
