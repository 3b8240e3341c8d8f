"""The velocity-mode step (:mod:`server.sim.velocity`): one pass over the drones in it.

For each drone ``d`` of ``ids``: cap the target ``target[d]`` at the speed limits (horizontal
part scaled, vertical clipped) and, per axis, at the geofence's braking curve (the fastest
speed that still stops at the face braking ``max_accel_mps2 / sqrt(3)`` per axis, less this
step's travel and a half step); the fenced axes get their velocity change first (at most that
per-axis braking), the others share what is left of ``max_accel_mps2 * dt``; then the
reference velocity, position (trapezoidal) and acceleration of the step. Arrays (N, 3),
C-contiguous, written in place.
"""

from __future__ import annotations

import math

from server.sim.kernels.jit import kernel


@kernel(inline=True)
def _stoppable(gap, speed, axis_brake, dt):
    gap = max(gap - (1.5 * abs(speed) + axis_brake) * dt, 0.0)
    return axis_brake * max(math.sqrt(0.25 + 2.0 * gap / (axis_brake * dt)) - 0.5, 0.0)


@kernel(inline=True)
def _axis(goal, p, v, lo, hi, axis_brake, dt):
    """(need, rest): the change a fenced axis needs first, or the free change of the axis."""
    fenced = min(max(goal, -_stoppable(p - lo, v, axis_brake, dt)),
                 _stoppable(hi - p, v, axis_brake, dt))
    change = fenced - v
    if fenced != goal:
        return min(max(change, -axis_brake), axis_brake), 0.0
    return 0.0, change


@kernel
def step_velocity(dt, ids, target, pos, vel, acc, lo, hi, max_horizontal, max_up, max_down,
                  max_accel):
    brake = max_accel * dt
    axis_brake = brake / math.sqrt(3.0)
    for d in ids:
        gx, gy = target[d, 0], target[d, 1]
        f = min(1.0, max_horizontal / max(math.hypot(gx, gy), 1e-300))
        gz = min(max(target[d, 2], -max_down), max_up)
        nx, rx = _axis(gx * f, pos[d, 0], vel[d, 0], lo[0], hi[0], axis_brake, dt)
        ny, ry = _axis(gy * f, pos[d, 1], vel[d, 1], lo[1], hi[1], axis_brake, dt)
        nz, rz = _axis(gz, pos[d, 2], vel[d, 2], lo[2], hi[2], axis_brake, dt)
        left = math.sqrt(max(brake * brake - (nx * nx + ny * ny + nz * nz), 0.0))
        size = math.sqrt(rx * rx + ry * ry + rz * rz)
        scale = min(1.0, left / max(size, 1e-300))
        _advance(d, 0, nx + rx * scale, pos, vel, acc, dt)
        _advance(d, 1, ny + ry * scale, pos, vel, acc, dt)
        _advance(d, 2, nz + rz * scale, pos, vel, acc, dt)


@kernel(inline=True)
def _advance(d, k, change, pos, vel, acc, dt):
    v = vel[d, k]
    v1 = v + change
    pos[d, k] = pos[d, k] + 0.5 * (v + v1) * dt
    vel[d, k] = v1
    acc[d, k] = change / dt
