"""The API's pydantic models at the edge (requests and responses). Timestamps are ISO 8601
UTC; ids are integers."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any, Generic, Literal, TypeVar

from pydantic import BaseModel, ConfigDict, Field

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
