"""The compiled kinematic step equals its numpy formulation bit for bit, on states that take
every branch: skipped at rest, on the track (at the setpoint, or within rounding), knocked
off it (left to the caller's chase), falling with the motors off, resting on the ground,
and touching the ground."""

from __future__ import annotations

import numpy as np

from server.sim.kernels.kinematics import step_kinematic

G = 9.81
TOL = 1e-9


def reference_step(dt, tol, g, sp_p, sp_v, sp_a, end_p, end_v, holding, powered, crashed,
                   pos, vel, on_track, on_ground, resting, lift) -> int:
    """:func:`step_kinematic` in numpy, over all drones at once (updates the state in place)."""
    act = ~(resting & np.where(powered, holding & on_track, on_ground))
    up = sp_a[2] + g
    lift[act] = np.sqrt(sp_a[0] * sp_a[0] + sp_a[1] * sp_a[1] + up * up)[act]
    gap = np.abs(sp_p - pos).max(axis=0)
    on = powered & (gap <= tol)
    on_track[act] = on[act]
    follow, chase = act & on, act & ~on & powered
    ground, fall = act & ~powered & on_ground, act & ~powered & ~on_ground
    pos[:, follow], vel[:, follow] = end_p[:, follow], end_v[:, follow]
    resting[follow] = ((sp_v[:, follow] == 0) & (sp_a[:, follow] == 0)).all(axis=0)
    resting[chase | fall] = False
    vel[:, ground] = 0.0
    resting[ground] = True
    pos[:, fall] += vel[:, fall] * dt
    pos[2, fall] -= 0.5 * g * dt * dt
    vel[2, fall] -= g * dt
    moved = follow | ground | fall
    down = moved & ~(pos[2] > 0.0)
    on_ground[moved] = down[moved]
    stop = down & ((vel[2] < 0.0) | crashed)
    pos[2, down] = 0.0
    vel[:, stop] = 0.0
    return int(chase.sum())


def _states(rng, n: int) -> dict[str, np.ndarray]:
    sp_p = rng.uniform(-50, 50, (3, n))
    sp_p[2] = np.abs(sp_p[2])
    kind = rng.integers(0, 4, n)  # at the setpoint, within rounding, off it, on the ground
    pos = sp_p.copy()
    pos[:, kind == 1] += rng.uniform(-1e-10, 1e-10, (3, int((kind == 1).sum())))
    pos[:, kind == 2] += rng.uniform(-1e-3, 1e-3, (3, int((kind == 2).sum())))
    pos[2, kind == 3] = 0.0
    crashed = rng.random(n) < 0.1
    end_p = sp_p + rng.uniform(-0.3, 0.3, (3, n))
    end_p[2, rng.random(n) < 0.1] = -1e-16  # a landing ending a hair below the ground
    sp_v, sp_a = rng.normal(0, 3, (3, n)), rng.normal(0, 2, (3, n))
    still = rng.random(n) < 0.3
    sp_v[:, still], sp_a[:, still] = 0.0, 0.0
    return {
        "sp_p": sp_p, "sp_v": sp_v, "sp_a": sp_a, "end_p": end_p,
        "end_v": rng.normal(0, 3, (3, n)), "holding": rng.random(n) < 0.5,
        "powered": (rng.random(n) < 0.7) & ~crashed, "crashed": crashed, "pos": pos,
        "vel": rng.normal(0, 2, (3, n)), "on_track": rng.random(n) < 0.7,
        "on_ground": pos[2] <= 0.0, "resting": rng.random(n) < 0.3, "lift": np.full(n, -1.0),
    }


def test_the_compiled_step_equals_its_numpy_formulation_bit_for_bit():
    rng = np.random.default_rng(12)
    for dt in (0.04, 0.005):
        compiled = _states(rng, 2000)
        before = {k: v.copy() for k, v in compiled.items()}
        reference = {k: v.copy() for k, v in compiled.items()}
        chasing = step_kinematic(dt, TOL, G, *compiled.values())
        assert chasing == reference_step(dt, TOL, G, *reference.values())
        for name in compiled:
            np.testing.assert_array_equal(compiled[name], reference[name], err_msg=name)
        # every branch was taken: chasing, skipped (lift untouched), on the track, fallen
        assert chasing > 0 and (compiled["lift"] == -1.0).any() and compiled["on_track"].any()
        falling = ~before["powered"] & ~compiled["on_ground"]
        assert (compiled["vel"][2, falling] < before["vel"][2, falling]).any()
