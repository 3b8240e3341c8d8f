"""The vehicle models by the names the command line uses."""

from __future__ import annotations

from control.fixed_wing import FixedWing
from control.point_mass import PointMass

#: name -> the model with its default limits (docs/control.md)
VEHICLES: dict[str, FixedWing | PointMass] = {"fixed-wing": FixedWing(),
                                             "quadrotor": PointMass()}


def vehicle(name: str) -> FixedWing | PointMass:
    """The named model, or a ValueError listing the names."""
    try:
        return VEHICLES[name]
    except KeyError:
        raise ValueError(f"unknown vehicle {name!r}; choose one of {', '.join(VEHICLES)}"
                         ) from None
