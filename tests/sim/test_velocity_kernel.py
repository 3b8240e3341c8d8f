"""The compiled velocity-mode step against the numpy formulation it replaced, on random states
near and far from the geofence, targets within and far beyond the limits."""

from __future__ import annotations

import numpy as np

from planner.limits import DroneLimits, Geofence
from server.sim.velocity import VelocityMode


def numpy_step(mode: VelocityMode, dt_s: float) -> None:
    """The numpy formulation (what the kernel replaced), on ``mode``'s arrays in place."""
    ids = np.flatnonzero(mode.active)
    lim = mode.limits
    p, v = mode.pos[ids], mode.vel[ids]
    goal = mode.target[ids].copy()
    horizontal = np.hypot(goal[:, 0], goal[:, 1])
    goal[:, :2] *= np.minimum(1.0, lim.max_speed_horizontal_mps
                              / np.maximum(horizontal, 1e-300))[:, None]
    goal[:, 2] = np.minimum(np.maximum(goal[:, 2], -lim.max_speed_down_mps),
                            lim.max_speed_up_mps)
    brake = lim.max_accel_mps2 * dt_s
    axis_brake = brake / np.sqrt(3.0)

    def stoppable(gap):
        gap = np.maximum(gap - (1.5 * np.abs(v) + axis_brake) * dt_s, 0.0)
        return axis_brake * np.maximum(np.sqrt(0.25 + 2.0 * gap / (axis_brake * dt_s)) - 0.5,
                                       0.0)

    fenced_goal = np.minimum(np.maximum(goal, -stoppable(p - mode._lo)),
                             stoppable(mode._hi - p))
    fenced = fenced_goal != goal
    change = fenced_goal - v
    need = np.where(fenced, np.minimum(np.maximum(change, -axis_brake), axis_brake), 0.0)
    rest = np.where(fenced, 0.0, change)
    left = np.sqrt(np.maximum(brake * brake - (need * need).sum(axis=1), 0.0))
    size = np.sqrt((rest * rest).sum(axis=1))
    change = need + rest * np.minimum(1.0, left / np.maximum(size, 1e-300))[:, None]
    v1 = v + change
    mode.pos[ids] = p + 0.5 * (v + v1) * dt_s
    mode.vel[ids] = v1
    mode.acc[ids] = change / dt_s


def _modes(seed: int, n: int = 500) -> tuple[VelocityMode, VelocityMode]:
    rng = np.random.default_rng(seed)
    fence = Geofence(min_xyz=(-20.0, -20.0, 0.0), max_xyz=(20.0, 20.0, 15.0))
    pair = []
    for _ in range(2):
        mode = VelocityMode(n, DroneLimits(), fence, 0.5)
        pair.append(mode)
    pos = rng.uniform((-20.5, -20.5, -0.5), (20.5, 20.5, 15.5), (n, 3))
    vel = rng.normal(0.0, 4.0, (n, 3))
    target = rng.normal(0.0, 6.0, (n, 3))
    active = rng.random(n) < 0.8
    for mode in pair:
        mode.enter(np.flatnonzero(active), pos[active], vel[active])
        mode.set_target(np.arange(n), target, 0.0)
    return pair[0], pair[1]


def test_the_kernel_equals_the_numpy_formulation():
    for seed in range(3):
        compiled, reference = _modes(seed)
        for _ in range(200):
            compiled.step(0.005)
            numpy_step(reference, 0.005)
        for name in ("pos", "vel", "acc"):
            np.testing.assert_allclose(getattr(compiled, name), getattr(reference, name),
                                       rtol=1e-12, atol=1e-12)


def test_the_step_keeps_the_acceleration_limit():
    compiled, _ = _modes(7)
    for _ in range(100):
        compiled.step(0.04)
        assert np.linalg.norm(compiled.acc, axis=1).max() <= 4.0 * (1 + 1e-12)
