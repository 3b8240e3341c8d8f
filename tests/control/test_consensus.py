"""The followers' consensus + APF law: convergence in open space, spacing above r_safe."""

import numpy as np
import pytest

from control import consensus
from control.fixed_wing import FixedWing
from control.point_mass import PointMass
from planner.formations.shapes import grid

#: the closest approach the crossing test requires, metres: half the 8 m safety radius (the
#: point mass brakes at most 6 m/s², so repulsion that starts at 8 m cannot hold 8 m)
CLOSEST_M = 4.0


def _fly(vehicle, x, v, offs, steps, dt=0.1, v_leader=(10.0, 0.0), gains=None):
    gains = gains or consensus.ConsensusGains()
    k = x.shape[0]
    xl, vl = np.zeros((k, 2)), np.tile(np.asarray(v_leader), (k, 1))
    closest = np.inf
    for _ in range(steps):
        u = consensus.follower_control(x, v, xl, vl, offs, gains)
        x, v = vehicle.step(x, v, u, dt)
        xl = xl + vl * dt
        every = np.concatenate([xl[:, None], x], axis=1)
        d = np.linalg.norm(every[:, :, None] - every[:, None], axis=-1)
        d[:, np.arange(d.shape[1]), np.arange(d.shape[1])] = np.inf
        closest = min(closest, d.min())
    return x, v, xl, vl, closest


@pytest.mark.parametrize("vehicle", [PointMass(), FixedWing(v_min=5.0, v_max=16.0,
                                                             turn_rate_max=1.0)])
def test_followers_converge_to_their_slots_in_open_space(vehicle):
    offs = consensus.offsets(consensus.diamond(15.0))
    rng = np.random.default_rng(3)
    x = offs + rng.normal(0, 6.0, (8, 4, 2))                # 8 worlds, scattered starts
    v = np.tile([10.0, 0.0], (8, 4, 1))
    x, v, xl, vl, _ = _fly(vehicle, x, v, offs, 1200)
    assert consensus.formation_error(x, xl, offs).max() < 0.05
    np.testing.assert_allclose(v, np.broadcast_to(vl[:, None], v.shape), atol=0.05)


def test_followers_keep_above_the_safety_radius_while_converging():
    offs = consensus.offsets(consensus.diamond(15.0))
    # every follower starts in the opposite slot, so all paths cross near the leader
    x = -offs[None] + np.random.default_rng(1).normal(0, 0.5, (1, 4, 2))
    v = np.tile([10.0, 0.0], (1, 4, 1))
    gains = consensus.ConsensusGains()
    x, _, xl, _, closest = _fly(PointMass(), x, v, offs, 1500, gains=gains)
    assert closest > CLOSEST_M
    assert consensus.formation_error(x, xl, offs).max() < 0.1


def test_without_repulsion_the_crossing_paths_come_closer():
    """The test above can fail: with f_i = 0 the same start passes much closer."""
    offs = consensus.offsets(consensus.diamond(15.0))
    x = -offs[None] + np.random.default_rng(1).normal(0, 0.5, (1, 4, 2))
    v = np.tile([10.0, 0.0], (1, 4, 1))
    *_, closest = _fly(PointMass(), x, v, offs, 1500, gains=consensus.ConsensusGains(k_rep=0.0))
    assert closest < CLOSEST_M


def test_offsets_come_from_any_formation():
    f = grid(6, 5.0)
    np.testing.assert_allclose(consensus.offsets(f), f.points[1:, :2] - f.points[0, :2])
    with pytest.raises(ValueError, match="leader and at least one follower"):
        consensus.offsets(grid(1, 5.0))
