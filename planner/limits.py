"""Flight envelope and scoring parameters shared by the planner, the simulator and the grader.

Every value has a working default; an assignment may override any of them.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class DroneLimits(BaseModel):
    """What one light-show quadrotor can do. Speeds in m/s, acceleration in m/s^2."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    max_speed_horizontal_mps: float = Field(8.0, gt=0)
    max_speed_up_mps: float = Field(3.0, gt=0)
    max_speed_down_mps: float = Field(2.0, gt=0)
    max_accel_mps2: float = Field(4.0, gt=0)


class Geofence(BaseModel):
    """The axis-aligned box drones must stay inside, metres (x east, y north, z up)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    min_xyz: tuple[float, float, float] = (-100.0, -100.0, 0.0)
    max_xyz: tuple[float, float, float] = (100.0, 100.0, 120.0)

    def contains(self, x: float, y: float, z: float) -> bool:
        lo, hi = self.min_xyz, self.max_xyz
        return lo[0] <= x <= hi[0] and lo[1] <= y <= hi[1] and lo[2] <= z <= hi[2]


class ScoringParams(BaseModel):
    """Parameters of the collision-risk and completion scoring (DESIGN.md, "Scoring").

    With the defaults a pair must stay about 1.65 m apart for P_coll < epsilon.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    drone_radius_m: float = Field(0.15, gt=0)
    d_safe_m: float = Field(1.0, gt=0)
    warning_distance_m: float = Field(2.0, gt=0)
    sigma_m: float = Field(0.1, gt=0)
    eta: float = Field(1.0, gt=0)
    epsilon: float = Field(1e-9, gt=0, lt=1)
    sigma_pos_m: float = Field(0.02, gt=0)
    completion_tolerance_m: float = Field(0.5, gt=0)
