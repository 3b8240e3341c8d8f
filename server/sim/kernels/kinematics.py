"""The kinematic fidelity's common case in one pass: drones that fly their setpoint exactly.

A powered drone is *on its track* while no coordinate is further than ``track_tol_m`` from the
setpoint at the start of the step, and it was on the track the step before or is within
``exact_tol_m`` of it now (see :class:`server.sim.vehicles.KinematicFleet`). Such a drone moves
to where the setpoint will be at the end of the step, ``sp_pos + dt (sp_vel + v1) / 2`` with
``v1 = sp_vel + dt sp_acc``; everything else is left for the caller.

Arrays: setpoint and state vectors (3, N) in m, m/s, m/s^2; ``on_track``, ``powered`` (N,).
"""

from __future__ import annotations

import numpy as np

from server.sim.kernels.jit import kernel


@kernel
def fly_setpoints(dt_s: float, track_tol_m: float, exact_tol_m: float, sp_pos: np.ndarray,
                  sp_vel: np.ndarray, sp_acc: np.ndarray, powered: np.ndarray, pos: np.ndarray,
                  vel: np.ndarray, on_track: np.ndarray) -> int:
    """Move the drones on their track (updating ``on_track`` in place); returns how many
    drones are not on it (their ``pos`` and ``vel`` are untouched)."""
    off = 0
    half_dt = 0.5 * dt_s
    for i in range(pos.shape[1]):
        gap = max(abs(sp_pos[0, i] - pos[0, i]), abs(sp_pos[1, i] - pos[1, i]),
                  abs(sp_pos[2, i] - pos[2, i]))
        on = (powered[i] and gap <= track_tol_m and (on_track[i] or gap <= exact_tol_m))
        on_track[i] = on
        if on:
            for c in range(3):
                v1 = sp_acc[c, i] * dt_s + sp_vel[c, i]
                vel[c, i] = v1
                pos[c, i] = (sp_vel[c, i] + v1) * half_dt + sp_pos[c, i]
        else:
            off += 1
    return off
