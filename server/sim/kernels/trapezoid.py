"""Sampling every drone's straight trapezoidal setpoint segment at one time, in one pass.

A segment starts at ``start`` (3, N) m at ``t0_s`` (N,) and runs along the unit ``direction``
(3, N) with the arc length of a trapezoidal profile (``length_m``, ``accel_mps2``,
``peak_mps``, ``ramp_s``, ``duration_s``, each (N,); see :class:`planner.profiles.Trapezoid`).
The arithmetic is :meth:`planner.profiles.Trapezoid.sample` operation for operation (same order,
so the same bits): before the start the setpoint rests at ``start``, after the end at the goal.
"""

from __future__ import annotations

import numpy as np

from server.sim.kernels.jit import kernel


@kernel
def sample_segments(t_s: float, t0_s: np.ndarray, length_m: np.ndarray, accel_mps2: np.ndarray,
                    peak_mps: np.ndarray, ramp_s: np.ndarray, duration_s: np.ndarray,
                    start: np.ndarray, direction: np.ndarray, pos: np.ndarray, vel: np.ndarray,
                    acc: np.ndarray) -> None:
    """Write the setpoint position (m), velocity (m/s) and acceleration (m/s^2) at ``t_s`` of
    every drone into ``pos``, ``vel``, ``acc`` (each (3, N))."""
    for i in range(t0_s.shape[0]):
        duration = duration_s[i]
        tau = min(max(t_s - t0_s[i], 0.0), duration)
        ramp = ramp_s[i]
        t_accel = min(tau, ramp)
        t_brake = max(tau - (duration - ramp), 0.0)
        a = accel_mps2[i]
        ramp_gap = t_accel - t_brake
        s = 0.5 * a * ramp_gap * (t_accel + t_brake) + peak_mps[i] * (tau - t_accel)
        s = min(s, length_m[i])
        s_dot = max(a * ramp_gap, 0.0)
        if tau < ramp:
            s_ddot = a  # accelerating
        elif t_brake > 0.0 and tau < duration:
            s_ddot = -a  # braking
        else:
            s_ddot = 0.0
        for c in range(3):
            d = direction[c, i]
            pos[c, i] = d * s + start[c, i]
            vel[c, i] = d * s_dot
            acc[c, i] = d * s_ddot
