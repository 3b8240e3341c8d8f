"""The simulator's home grid is the planner's, and it must fit inside the geofence."""

from __future__ import annotations

import pytest

from planner.ground import HOME_SPACING_M, grid_half_extent_m, ground_grid
from planner.limits import Geofence
from server.sim.config import EngineConfig


def test_the_largest_home_grid_the_default_geofence_holds():
    assert EngineConfig(n_drones=81 * 81).home_positions()[:, :2].max() == pytest.approx(100.0)
    with pytest.raises(ValueError, match=r"home grid of 6562 drones 2.5 m apart.*widen the "
                                         r"geofence or fly fewer drones"):
        EngineConfig(n_drones=81 * 81 + 1)
    wide = Geofence(min_xyz=(-1000.0, -1000.0, 0.0), max_xyz=(1000.0, 1000.0, 120.0))
    assert EngineConfig(n_drones=16_000, geofence=wide).n_drones == 16_000


@pytest.mark.parametrize("n", [1, 2, 5, 16, 17, 100])
def test_half_extent_is_the_grids(n):
    grid = ground_grid(n)
    assert grid_half_extent_m(n) == pytest.approx((grid[:, 0].max(), grid[:, 1].max()))
    assert EngineConfig(n_drones=n).grid_spacing_m == HOME_SPACING_M
