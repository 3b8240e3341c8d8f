"""The kinematic fidelity's step in one pass, for every drone that does not chase its setpoint.

A powered drone is *on its track* while no coordinate is further than ``exact_tol_m`` from the
setpoint at the start of the step (``sp_pos``: it ended the last step there, so only rounding
or a knock — ground contact, a crash, a jump of the setpoint — puts it further). Such a drone
ends the step exactly at the setpoint's state at the end of the step, ``end_pos`` and
``end_vel``: its recorded motion is the trapezoid itself, sampled, whatever phase corners fall
inside the step. A drone whose motors are off falls under gravity (no drag) or, on the ground,
rests. A powered drone off its track is left to the caller (it chases the setpoint). Every
drone this kernel moves then meets the ground: nothing stays below ``z = 0``, and a drone there
that is moving down, or has crashed, stops. For every drone ``lift`` gets ``|sp_acc + g|``
(m/s^2) at the start of the step, from which the caller draws the battery. Drones for which a
step would change nothing are skipped (see :func:`step_kinematic`).

(Computing the setpoint inside this pass instead of sampling it first was tried: the fused
loop has too many branches for the compiler to vectorize, and took longer than the two.)

Arrays: setpoint and state vectors (3, N) in m, m/s, m/s^2; flags (N,) bool; ``lift`` (N,).
"""

from __future__ import annotations

import math

import numpy as np

from server.sim.kernels.jit import kernel


@kernel
def step_kinematic(dt_s: float, exact_tol_m: float, gravity_mps2: float,
                   sp_pos: np.ndarray, sp_vel: np.ndarray, sp_acc: np.ndarray,
                   end_pos: np.ndarray, end_vel: np.ndarray, holding: np.ndarray,
                   powered: np.ndarray, crashed: np.ndarray,
                   pos: np.ndarray, vel: np.ndarray, on_track: np.ndarray, on_ground: np.ndarray,
                   resting: np.ndarray, lift: np.ndarray) -> int:
    """Step every drone but the chasing ones from the setpoint at the start of the step
    (``sp_*``) to the one at its end (``end_*``); returns how many chase (their state is
    untouched).

    ``resting`` (N,) is the kernel's own record of drones for which a step changes nothing:
    on their track at a setpoint at rest, or motors off on the ground. Such a drone is skipped
    while it stays so: on the ground with the motors off, or on its track with ``holding``
    (N,) saying its setpoint is still the end point of a finished segment.
    """
    chasing = 0
    for i in range(pos.shape[1]):
        if resting[i]:
            if powered[i]:
                if holding[i] and on_track[i]:
                    continue
            elif on_ground[i]:
                continue
        spx, spy, spz = sp_pos[0, i], sp_pos[1, i], sp_pos[2, i]
        svx, svy, svz = sp_vel[0, i], sp_vel[1, i], sp_vel[2, i]
        sax, say, saz = sp_acc[0, i], sp_acc[1, i], sp_acc[2, i]
        up = saz + gravity_mps2
        lift[i] = math.sqrt(sax * sax + say * say + up * up)
        gap = max(abs(spx - pos[0, i]), abs(spy - pos[1, i]), abs(spz - pos[2, i]))
        on = powered[i] and gap <= exact_tol_m
        on_track[i] = on
        if on:
            for c in range(3):
                pos[c, i] = end_pos[c, i]
                vel[c, i] = end_vel[c, i]
            resting[i] = (svx == 0.0 and svy == 0.0 and svz == 0.0 and sax == 0.0
                          and say == 0.0 and saz == 0.0)
        elif powered[i]:
            resting[i] = False
            chasing += 1
            continue
        elif on_ground[i]:
            for c in range(3):
                vel[c, i] = 0.0
            resting[i] = True
        else:  # ballistic
            for c in range(3):
                pos[c, i] += vel[c, i] * dt_s
            pos[2, i] -= 0.5 * gravity_mps2 * dt_s * dt_s
            vel[2, i] -= gravity_mps2 * dt_s
            resting[i] = False
        if pos[2, i] > 0.0:
            on_ground[i] = False
        else:
            on_ground[i] = True
            pos[2, i] = 0.0
            if vel[2, i] < 0.0 or crashed[i]:
                for c in range(3):
                    vel[c, i] = 0.0
    return chasing
