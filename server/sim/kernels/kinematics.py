"""The kinematic fidelity's step in one pass, for every drone that does not chase its setpoint.

A powered drone is *on its track* while no coordinate is further than ``track_tol_m`` from the
setpoint at the start of the step, and it was on the track the step before or is within
``exact_tol_m`` of it now (see :class:`server.sim.vehicles.KinematicFleet`). Such a drone moves
to where the setpoint will be at the end of the step, ``sp_pos + dt (sp_vel + v1) / 2`` with
``v1 = sp_vel + dt sp_acc``. A drone whose motors are off falls under gravity (no drag) or, on
the ground, rests. A powered drone off its track is left to the caller (it chases the
setpoint). Every drone this kernel moves then meets the ground: nothing stays below ``z = 0``,
and a drone there that is moving down, or has crashed, stops. For every drone ``lift`` gets
``|sp_acc + g|`` (m/s^2), from which the caller draws the battery.

(Computing the setpoint inside this pass instead of sampling it first was tried: the fused
loop has too many branches for the compiler to vectorize, and took longer than the two.)

Arrays: setpoint and state vectors (3, N) in m, m/s, m/s^2; flags (N,) bool; ``lift`` (N,).
"""

from __future__ import annotations

import math

import numpy as np

from server.sim.kernels.jit import kernel


@kernel(inline=True)
def _move(i: int, dt_s: float, track_tol_m: float, exact_tol_m: float, gravity_mps2: float,
          spx: float, spy: float, spz: float, svx: float, svy: float, svz: float, sax: float,
          say: float, saz: float, powered: np.ndarray, crashed: np.ndarray, pos: np.ndarray,
          vel: np.ndarray, on_track: np.ndarray, on_ground: np.ndarray,
          lift: np.ndarray) -> int:
    """Step drone ``i`` towards the setpoint ``sp*`` given for the start of the step; 1 if it
    chases instead (its state untouched), else 0."""
    up = saz + gravity_mps2
    lift[i] = math.sqrt(sax * sax + say * say + up * up)
    gap = max(abs(spx - pos[0, i]), abs(spy - pos[1, i]), abs(spz - pos[2, i]))
    on = powered[i] and gap <= track_tol_m and (on_track[i] or gap <= exact_tol_m)
    on_track[i] = on
    if on:
        half_dt = 0.5 * dt_s
        vx, vy, vz = sax * dt_s + svx, say * dt_s + svy, saz * dt_s + svz
        vel[0, i], vel[1, i], vel[2, i] = vx, vy, vz
        pos[0, i] = (svx + vx) * half_dt + spx
        pos[1, i] = (svy + vy) * half_dt + spy
        pos[2, i] = (svz + vz) * half_dt + spz
    elif powered[i]:
        return 1
    elif on_ground[i]:
        for c in range(3):
            vel[c, i] = 0.0
    else:  # ballistic
        for c in range(3):
            pos[c, i] += vel[c, i] * dt_s
        pos[2, i] -= 0.5 * gravity_mps2 * dt_s * dt_s
        vel[2, i] -= gravity_mps2 * dt_s
    if pos[2, i] > 0.0:
        on_ground[i] = False
    else:
        on_ground[i] = True
        pos[2, i] = 0.0
        if vel[2, i] < 0.0 or crashed[i]:
            for c in range(3):
                vel[c, i] = 0.0
    return 0


@kernel
def step_kinematic(dt_s: float, track_tol_m: float, exact_tol_m: float, gravity_mps2: float,
                   sp_pos: np.ndarray, sp_vel: np.ndarray, sp_acc: np.ndarray,
                   powered: np.ndarray, crashed: np.ndarray, pos: np.ndarray, vel: np.ndarray,
                   on_track: np.ndarray, on_ground: np.ndarray, lift: np.ndarray) -> int:
    """Step every drone but the chasing ones towards the setpoint arrays; returns how many
    chase."""
    chasing = 0
    for i in range(pos.shape[1]):
        chasing += _move(i, dt_s, track_tol_m, exact_tol_m, gravity_mps2, sp_pos[0, i],
                         sp_pos[1, i], sp_pos[2, i], sp_vel[0, i], sp_vel[1, i], sp_vel[2, i],
                         sp_acc[0, i], sp_acc[1, i], sp_acc[2, i], powered, crashed, pos, vel,
                         on_track, on_ground, lift)
    return chasing
