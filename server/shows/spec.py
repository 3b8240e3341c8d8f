"""The show builder's document: saved formations in order, each held, with LED keyframes,
a planning method and its settings. Stored as ``shows.data["spec"]`` (kind ``builder``).

Units: seconds (``hold_s``, a keyframe's ``t_s`` after its formation is reached), metres
(``keep_m``, ``cell_m``), colours 0..255. A keyframe sets the colour and the effect of one
*group* of the formation's drones (all of them without ``group``): the formation's box cut
into ``parts`` equal slices along ``axis``, ``part`` counted from the low end (``x``: west to
east, ``z``: bottom to top). The other drones keep their colour and effect; keyframes of one
step apply in time order (at the same time, in the order given).
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator, model_validator

from planner.leds import EFFECTS
from planner.trajectories.methods import METHODS

FORMAT, VERSION = "showlab-show-builder", 1
Channel = Annotated[int, Field(ge=0, le=255)]
Method = Literal[METHODS]  # type: ignore[valid-type]
MAX_STEPS, MAX_KEYFRAMES, MAX_HOLD_S = 12, 16, 600.0


class _In(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Group(_In):
    axis: Literal["x", "y", "z"] = "x"
    parts: int = Field(2, ge=2, le=8)
    part: int = Field(0, ge=0, le=7, description="0: the slice at the low end of axis")

    @model_validator(mode="after")
    def _part_exists(self) -> Group:
        if self.part >= self.parts:
            raise ValueError(f"part {self.part} does not exist: parts are 0 to {self.parts - 1}")
        return self


class Keyframe(_In):
    t_s: float = Field(0.0, ge=0, le=MAX_HOLD_S, description="after the formation is reached")
    color: tuple[Channel, Channel, Channel] | None = Field(
        None, description="none: the formation's own colours")
    effect: Literal[EFFECTS] = "solid"  # type: ignore[valid-type]
    group: Group | None = Field(None, description="none: every drone of the formation")


class Step(_In):
    formation_id: int = Field(ge=1, le=2**31 - 1)
    hold_s: float = Field(2.0, ge=0, le=MAX_HOLD_S)
    method: Method | None = Field(None, description="none: the show's method")
    leds: list[Keyframe] = Field(default_factory=list, max_length=MAX_KEYFRAMES)

    @field_validator("leds")
    @classmethod
    def _keyframes_fit(cls, leds: list[Keyframe], info: ValidationInfo) -> list[Keyframe]:
        hold_s = info.data.get("hold_s", MAX_HOLD_S)
        for key in leds:
            if key.t_s > hold_s:
                raise ValueError(f"a keyframe at {key.t_s:g} s is after the {hold_s:g} s "
                                 "hold; hold longer or start it sooner")
        return leds


class PlanSettings(_In):
    """What ``showlab plan`` takes as options (none: its defaults)."""

    keep_m: float | None = Field(None, ge=1.0, le=20, description="distance kept between "
                                 "drones; none: what the scoring needs (about 1.64 m)")
    assignment: Literal["min_sum_squares", "bottleneck", "greedy"] | None = None
    extra: Literal["hold", "land"] | None = None
    seed: int | None = Field(None, ge=0, le=2**31 - 1)
    generations: int | None = Field(None, ge=1, le=300)
    population: int | None = Field(None, ge=4, le=200)
    cell_m: float | None = Field(None, ge=0.5, le=10)


class ShowIn(_In):
    name: str = Field(min_length=1, max_length=200)
    steps: list[Step] = Field(min_length=1, max_length=MAX_STEPS)
    method: Method = "auto"
    landing_method: Method = "auto"
    settings: PlanSettings = PlanSettings()
