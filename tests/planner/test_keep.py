"""Every method keeps the distance it is given, or refuses naming what to change; ``auto``."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.risk import required_separation_m
from planner.trajectories import (
    SeparationShortfall,
    closest_approach,
    ground_grid,
    plan_transition,
)
from planner.trajectories.capt import spread_about_base, spread_synchronized


def _ring(n: int, spacing: float, z: float) -> np.ndarray:
    radius = spacing / (2 * np.sin(np.pi / n))
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.c_[radius * np.cos(a), np.zeros(n), z + radius * np.sin(a)]


GRID_2M = ground_grid(16, 2.0) + [0, 0, 30]
RING_2M = _ring(16, 2.0, 30.0)


def test_capt_refuses_a_distance_it_does_not_keep_and_says_what_to_change():
    with pytest.raises(ValueError, match=r"1\.414 m apart.*keep 1\.644 m.*2\.33 m apart.*auto"):
        plan_transition("capt", GRID_2M, RING_2M)
    with pytest.raises(ValueError, match=r"keep 1\.700 m"):
        plan_transition("capt", ground_grid(16, 2.3) + [0, 0, 30], _ring(16, 2.3, 30.0),
                        d_safe_m=1.7)
    plan = plan_transition("capt", GRID_2M, RING_2M, d_safe_m=1.4)
    assert closest_approach(plan)[0] == pytest.approx(plan.meta["min_separation_m"])


def test_a_refusal_carries_the_distances_kept_and_needed_and_auto_reads_them():
    with pytest.raises(SeparationShortfall) as refused:
        plan_transition("capt", GRID_2M, RING_2M, d_safe_m=1.9)
    capt = refused.value
    assert (capt.method, capt.needed_m) == ("capt", 1.9)
    assert capt.kept_m == pytest.approx(np.sqrt(2.0), abs=1e-3) and capt.pair[0] != capt.pair[1]
    assert "2.69 m apart" in capt.advice and str(capt) == f"{capt.reason}; {capt.advice}"
    why = plan_transition("auto", GRID_2M, RING_2M, d_safe_m=1.9).meta["chosen_because"]
    assert why.startswith(capt.reason + "; ") and capt.advice not in why


def test_genetic_refuses_through_the_same_shortfall():
    with pytest.raises(SeparationShortfall, match=r"^genetic: drones .* must keep 5\.000 m; "
                                                  "give it more generations"):
        plan_transition("genetic", GRID_2M[:4], RING_2M[:4], d_safe_m=5.0, generations=0)


@pytest.mark.parametrize("keep", [None, 1.9])
def test_auto_keeps_the_distance_and_says_why(keep):
    need = keep or required_separation_m()
    plan = plan_transition("auto", GRID_2M, RING_2M, d_safe_m=keep)
    assert closest_approach(plan)[0] >= need
    assert plan.method in ("spread", "staged")
    assert "capt: drones" in plan.meta["chosen_because"]
    wide = plan_transition("auto", ground_grid(16) + [0, 0, 5], ground_grid(16) + [3, 0, 30])
    assert wide.method == "capt" and wide.meta["chosen_because"].startswith("capt keeps")


def test_auto_says_why_no_method_can_keep_a_distance_the_formations_break():
    dense = ground_grid(9, 1.0) + [0, 0, 20]
    with pytest.raises(ValueError, match="auto: no method keeps the distance"):
        plan_transition("auto", ground_grid(9) + [0, 0, 5], dense)


def test_spreading_only_moves_pairs_apart_and_keeps_the_base():
    points = RING_2M
    wide, factor = spread_about_base(points, 2.4)
    assert factor == pytest.approx(1.2)
    assert wide[:, 2].min() == pytest.approx(points[:, 2].min())
    d0 = np.linalg.norm(points[:, None] - points[None], axis=2)
    d1 = np.linalg.norm(wide[:, None] - wide[None], axis=2)
    np.testing.assert_allclose(d1, factor * d0)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.integers(4, 30))
def test_spread_keeps_the_distance_on_random_formations(seed, n):
    rng = np.random.default_rng(seed)
    keep = 1.644

    def spaced(z: float) -> np.ndarray:  # random points at least `keep` apart
        pts = [rng.uniform(-8, 8, 3)]
        while len(pts) < n:
            p = rng.uniform(-8, 8, 3)
            if np.linalg.norm(np.array(pts) - p, axis=1).min() >= keep:
                pts.append(p)
        return np.array(pts) + [0, 0, z]

    plan = spread_synchronized(spaced(20.0), spaced(40.0), d_safe_m=keep)
    assert closest_approach(plan)[0] >= keep
