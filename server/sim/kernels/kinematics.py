"""The kinematic fidelity's step in one pass, for every drone that does not chase its setpoint.

A powered drone is *on its track* while no coordinate is further than ``track_tol_m`` from the
setpoint at the start of the step, and it was on the track the step before or is within
``exact_tol_m`` of it now (see :class:`server.sim.vehicles.KinematicFleet`). Such a drone moves
to where the setpoint will be at the end of the step, ``sp_pos + dt (sp_vel + v1) / 2`` with
``v1 = sp_vel + dt sp_acc``. A drone whose motors are off falls under gravity (no drag) or, on
the ground, rests. A powered drone off its track is left to the caller (it chases the
setpoint). Every drone this kernel moves then meets the ground: nothing stays below ``z = 0``,
and a drone there that is moving down, or has crashed, stops.

Arrays: setpoint and state vectors (3, N) in m, m/s, m/s^2; flags (N,) bool.
"""

from __future__ import annotations

import numpy as np

from server.sim.kernels.jit import kernel


@kernel
def step_kinematic(dt_s: float, track_tol_m: float, exact_tol_m: float, gravity_mps2: float,
                   sp_pos: np.ndarray, sp_vel: np.ndarray, sp_acc: np.ndarray,
                   powered: np.ndarray, crashed: np.ndarray, pos: np.ndarray, vel: np.ndarray,
                   on_track: np.ndarray, on_ground: np.ndarray) -> int:
    """Step every drone but the chasing ones (updating ``on_track`` and ``on_ground`` of those
    it steps); returns how many chase (powered, off their track: state untouched)."""
    chasing = 0
    half_dt = 0.5 * dt_s
    fall_dz = 0.5 * gravity_mps2 * dt_s * dt_s
    for i in range(pos.shape[1]):
        gap = max(abs(sp_pos[0, i] - pos[0, i]), abs(sp_pos[1, i] - pos[1, i]),
                  abs(sp_pos[2, i] - pos[2, i]))
        on = powered[i] and gap <= track_tol_m and (on_track[i] or gap <= exact_tol_m)
        on_track[i] = on
        if on:
            for c in range(3):
                v1 = sp_acc[c, i] * dt_s + sp_vel[c, i]
                vel[c, i] = v1
                pos[c, i] = (sp_vel[c, i] + v1) * half_dt + sp_pos[c, i]
        elif powered[i]:
            chasing += 1
            continue
        elif on_ground[i]:
            for c in range(3):
                vel[c, i] = 0.0
        else:  # ballistic
            for c in range(3):
                pos[c, i] += vel[c, i] * dt_s
            pos[2, i] -= fall_dz
            vel[2, i] -= gravity_mps2 * dt_s
        # the ground (written out here: a call per drone costs more than the whole step)
        if pos[2, i] > 0.0:
            on_ground[i] = False
        else:
            on_ground[i] = True
            pos[2, i] = 0.0
            if vel[2, i] < 0.0 or crashed[i]:
                for c in range(3):
                    vel[c, i] = 0.0
    return chasing
