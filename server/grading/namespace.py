"""What a rubric's field paths read: the report's fields plus the grader's own.

``namespace(report, start, target, formation)`` is ``report.model_dump(mode="json")`` with
four more keys: ``warning_codes`` (the report's warning codes, most serious first), ``start``
and ``target`` (:class:`TargetResult`: how the show met those formations) and ``formation``
(:class:`~server.grading.follow_check.FollowResult`: the followers behind a scripted leader;
null when the assignment has none). ``known_field(path)``
checks a dotted path against these models' fields without a show (the loader uses it).
"""

from __future__ import annotations

import types
import typing
from typing import Any

from pydantic import BaseModel, Field

from planner.report import Report
from server.grading.follow_check import FollowResult
from server.grading.formation_check import FormationResult


class TargetResult(FormationResult):
    """The target formation's result, and whether it came after the start formation."""

    after_start: bool = Field(
        description="the target was reached after the start formation was first reached")


class GraderFields(BaseModel):
    """The fields the grader adds beside the report's."""

    warning_codes: list[str]
    start: FormationResult
    target: TargetResult
    formation: FollowResult | None = None


def namespace(report: Report, start: FormationResult, target: TargetResult,
              formation: FollowResult | None = None) -> dict[str, Any]:
    """The dict a rubric is evaluated against (see the module docstring)."""
    extra = GraderFields(warning_codes=[w.code for w in report.warnings], start=start,
                         target=target, formation=formation)
    return report.model_dump(mode="json") | extra.model_dump(mode="json")


def known_field(path: str) -> bool:
    """Whether ``path`` names a field of the report or of :class:`GraderFields`."""
    head, *rest = path.split(".")
    for model in (GraderFields, Report):
        if head in model.model_fields:
            return _walk(model.model_fields[head].annotation, rest)
    return False


def _walk(annotation: Any, parts: list[str]) -> bool:
    if not parts:
        return True
    model = _model_in(annotation)
    if model is None or parts[0] not in model.model_fields:
        return False
    return _walk(model.model_fields[parts[0]].annotation, parts[1:])


def _model_in(annotation: Any) -> type[BaseModel] | None:
    """The pydantic model inside ``annotation`` (``Model``, ``Model | None``), else None."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        for arg in typing.get_args(annotation):
            if (found := _model_in(arg)) is not None:
                return found
    return None
