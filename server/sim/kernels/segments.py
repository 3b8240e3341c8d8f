"""Every drone's straight trapezoidal setpoint segment: starting segments, and sampling all of
them at one time (or only those begun since a sample at that time), each in one pass.

A segment starts at ``start`` (3, N) m at ``t0_s`` (N,) and runs along the unit ``direction``
(3, N) with the arc length of a trapezoidal profile (``length_m``, ``accel_mps2``,
``peak_mps``, ``ramp_s``, ``duration_s``, each (N,); see :class:`planner.profiles.Trapezoid`).
The arithmetic is that of :func:`planner.profiles.max_speed_along`, :meth:`Trapezoid.of
<planner.profiles.Trapezoid.of>` and :meth:`Trapezoid.sample <planner.profiles.Trapezoid.sample>`
operation for operation (same order, so the same bits; a test checks it): a planned show and a
flown one share their timing exactly. Before the start the setpoint rests at ``start``, after
the end at the goal.
"""

from __future__ import annotations

import math

import numpy as np

from server.sim.kernels.jit import kernel


@kernel(inline=True)
def arc(elapsed_s: float, length_m: float, accel_mps2: float, peak_mps: float, ramp_s: float,
        duration_s: float) -> tuple[float, float, float]:
    """Arc length (m), path speed (m/s) and path acceleration (m/s^2) of one trapezoidal
    profile ``elapsed_s`` after its start (clipped to the segment)."""
    tau = min(max(elapsed_s, 0.0), duration_s)
    t_accel = min(tau, ramp_s)
    t_brake = max(tau - (duration_s - ramp_s), 0.0)
    ramp_gap = t_accel - t_brake
    s = 0.5 * accel_mps2 * ramp_gap * (t_accel + t_brake) + peak_mps * (tau - t_accel)
    s = min(s, length_m)
    s_dot = max(accel_mps2 * ramp_gap, 0.0)
    if tau < ramp_s:
        s_ddot = accel_mps2  # accelerating
    elif t_brake > 0.0 and tau < duration_s:
        s_ddot = -accel_mps2  # braking
    else:
        s_ddot = 0.0
    return s, s_dot, s_ddot


@kernel(inline=True)
def write_sample(i: int, t_s: float, t0_s: np.ndarray, length_m: np.ndarray,
                 accel_mps2: np.ndarray, peak_mps: np.ndarray, ramp_s: np.ndarray,
                 duration_s: np.ndarray, start: np.ndarray, direction: np.ndarray,
                 pos: np.ndarray, vel: np.ndarray, acc: np.ndarray) -> bool:
    """Write drone ``i``'s setpoint at ``t_s`` into column ``i`` of ``pos``, ``vel``, ``acc``;
    returns whether its segment has ended by then."""
    elapsed = t_s - t0_s[i]
    s, s_dot, s_ddot = arc(elapsed, length_m[i], accel_mps2[i], peak_mps[i], ramp_s[i],
                           duration_s[i])
    for c in range(3):
        d = direction[c, i]
        pos[c, i] = d * s + start[c, i]
        vel[c, i] = d * s_dot
        acc[c, i] = d * s_ddot
    return elapsed >= duration_s[i]


@kernel
def sample_segments(t_s: float, t0_s: np.ndarray, length_m: np.ndarray, accel_mps2: np.ndarray,
                    peak_mps: np.ndarray, ramp_s: np.ndarray, duration_s: np.ndarray,
                    start: np.ndarray, direction: np.ndarray, settled: np.ndarray,
                    remember: bool, pos: np.ndarray, vel: np.ndarray, acc: np.ndarray) -> None:
    """Write the setpoint position (m), velocity (m/s) and acceleration (m/s^2) at ``t_s`` of
    every drone into ``pos``, ``vel``, ``acc`` (each (3, N)).

    Drones flagged in ``settled`` (N,) are skipped: their segment had ended when these outputs
    were last written, so they hold its final values already. With ``remember``, drones whose
    segment has ended by ``t_s`` are flagged once written.
    """
    for i in range(t0_s.shape[0]):
        if settled[i]:
            continue
        ended = write_sample(i, t_s, t0_s, length_m, accel_mps2, peak_mps, ramp_s, duration_s,
                             start, direction, pos, vel, acc)
        if remember and ended:
            settled[i] = True


@kernel
def resample_drones(t_s: float, ids: np.ndarray, t0_s: np.ndarray, length_m: np.ndarray,
                    accel_mps2: np.ndarray, peak_mps: np.ndarray, ramp_s: np.ndarray,
                    duration_s: np.ndarray, start: np.ndarray, direction: np.ndarray,
                    settled: np.ndarray, pos: np.ndarray, vel: np.ndarray,
                    acc: np.ndarray) -> None:
    """Rewrite, at ``t_s``, only drones ``ids`` (k,) (segments begun since the outputs were
    written at that same time; repeats are harmless); those whose new segment has ended by
    ``t_s`` are flagged in ``settled``. The other drones hold their values already."""
    for j in range(ids.shape[0]):
        i = ids[j]
        if write_sample(i, t_s, t0_s, length_m, accel_mps2, peak_mps, ramp_s, duration_s, start,
                        direction, pos, vel, acc):
            settled[i] = True


#: :func:`begin_segments` results besides success
BAD_ID, NOT_FINITE = -1, -2


@kernel
def begin_segments(ids: np.ndarray, start: np.ndarray, goal: np.ndarray, speed_mps: np.ndarray,
                   t0_s: float, max_horizontal_mps: float, max_up_mps: float,
                   max_down_mps: float, max_accel_mps2: float, starts: np.ndarray,
                   goals: np.ndarray, direction: np.ndarray, t0s: np.ndarray,
                   length_m: np.ndarray, accel_mps2: np.ndarray, peak_mps: np.ndarray,
                   ramp_s: np.ndarray, duration_s: np.ndarray, durations_out: np.ndarray) -> int:
    """Start segments for drones ``ids`` (k,) from ``start`` to ``goal`` (k, 3) at the asked
    path speeds ``speed_mps`` (k,, > 0), capped per axis by the limits.

    Writes the per-drone arrays (``starts``, ``goals``, ``direction`` (3, N) and the profile
    (N,)) and each segment's duration to ``durations_out`` (k,). Returns 0, or
    :data:`BAD_ID` / :data:`NOT_FINITE` having written nothing if an id is outside 0..N-1 or a
    coordinate is not finite.
    """
    n = t0s.shape[0]
    for j in range(ids.shape[0]):
        if not 0 <= ids[j] < n:
            return BAD_ID
        for c in range(3):
            if not (math.isfinite(start[j, c]) and math.isfinite(goal[j, c])):
                return NOT_FINITE
    for j in range(ids.shape[0]):
        i = ids[j]
        dx, dy, dz = goal[j, 0] - start[j, 0], goal[j, 1] - start[j, 1], goal[j, 2] - start[j, 2]
        length = math.sqrt(dx * dx + dy * dy + dz * dz)
        if length > 0:
            dx, dy, dz = dx / length, dy / length, dz / length
        else:
            dx, dy, dz = 0.0, 0.0, 0.0
        horizontal = math.hypot(dx, dy)
        cap = max_horizontal_mps / horizontal if horizontal > 0 else math.inf
        vertical = abs(dz)
        if vertical > 0:
            cap = min(cap, (max_up_mps if dz > 0 else max_down_mps) / vertical)
        speed = min(speed_mps[j], cap)
        peak = min(speed, math.sqrt(length * max_accel_mps2))
        ramp = peak / max_accel_mps2
        cruise = (length / peak if peak > 0 else 0.0) - ramp
        duration = 2.0 * ramp + max(cruise, 0.0)
        for c, (s, g, d) in enumerate(((start[j, 0], goal[j, 0], dx), (start[j, 1], goal[j, 1], dy),
                                       (start[j, 2], goal[j, 2], dz))):
            starts[c, i] = s
            goals[c, i] = g
            direction[c, i] = d
        t0s[i] = t0_s
        length_m[i] = length
        accel_mps2[i] = max_accel_mps2
        peak_mps[i] = peak
        ramp_s[i] = ramp
        duration_s[i] = duration
        durations_out[j] = duration
    return 0
