"""Grading results as pydantic models: JSON for ``showlab grade`` and, later, the runs table.

Points: a criterion earns ``weight * credit`` (credit in [0, 1]) per scenario. A scenario's
points are the sum over criteria. The score is the mean over the *counted* scenarios — the
``test`` ones, or the ``validation`` ones when the assignment has no test scenario — so every
score lies in ``[0, max_score]`` with ``max_score`` the sum of the weights.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, Field

from planner.findings import Outcome
from server.grading.namespace import TargetResult


class CriterionResult(BaseModel):
    """One criterion in one scenario."""

    name: str
    points: float = Field(description="weight x credit")
    max_points: float = Field(description="the criterion's weight")
    passed: bool = Field(description="the check held (partial credit does not pass)")
    value: Any = Field(None, description="the field's value (null: missing)")
    message: str = Field(description="what was measured against what, for the student")


class ScenarioResult(BaseModel):
    """One scenario's run and its rubric."""

    name: str
    kind: Literal["validation", "test"]
    seed: int
    outcome: Outcome = Field(description="how the script ended in this scenario")
    message: str = Field(description="the sandbox's sentence about how it ended")
    points: float
    max_points: float
    criteria: list[CriterionResult]
    run_s: float = Field(description="wall-clock seconds of the sandboxed run")
    target: TargetResult | None = Field(
        None, description="how the show met the assignment's target formation (any drone on "
                          "any point, within the completion tolerance)")


class CriterionSummary(BaseModel):
    """A criterion's points, averaged over the counted scenarios."""

    name: str
    points: float
    max_points: float


class GradeResult(BaseModel):
    """One script graded against one assignment."""

    assignment: str = Field(description="the assignment's slug")
    title: str
    script: str = Field(description="the script's file name")
    score: float = Field(description="mean points over the counted scenarios")
    max_score: float = Field(description="sum of the rubric's weights")
    counted: Literal["validation", "test"] = Field(description="which scenarios the score counts")
    validation_score: float | None = Field(description="mean over validation scenarios")
    test_score: float | None = Field(description="mean over test scenarios")
    criteria: list[CriterionSummary]
    scenarios: list[ScenarioResult]
    isolation: str = Field(description="what held the script (the sandbox's description)")

    @property
    def full_marks(self) -> bool:
        return self.score >= self.max_score - 1e-9
