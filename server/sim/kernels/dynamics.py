"""The dynamic fidelity's physics step in one compiled call: every rigid-body quadrotor.

:func:`step_quadrotors` runs the controller, the rotors, the integration, the attitude update
and the ground contact of :class:`server.sim.vehicles.DynamicFleet` (whose docstring has the
equations) for every drone, reading the setpoint and writing the state in place. The
arithmetic follows the numpy formulation it replaced operation for operation, except that the
attitude update chooses between Taylor series and sin/cos per drone (the four-term series up
to 0.1 rad per step, accurate to 1e-15) and the 4 x 4 mixer and allocation products are summed
in index order.

It is four loops over the drones (controller, rotors, translation and ground, rates and
attitude), each touching few arrays, plus a fifth for the rare drones that turn faster than
0.1 rad a step: LLVM vectorizes a loop (four drones per instruction) only when it can check
cheaply that its arrays do not overlap, which one loop over all fifteen arrays defeats. For the
same reason the constants reach the loops as a tuple of scalars rather than an array. Lanes
and the scalar remainder do the same IEEE operations, so a drone's result does not depend on
its index or on the fleet size.

Arrays (float64 unless said; vectors (3, N) and rotors (4, N), C-contiguous, one row per
component, as the fleet keeps them):

* read: ``sp_pos`` m, ``sp_vel`` m/s, ``sp_acc`` m/s^2 (the setpoint at the start of the step);
  ``armed``, ``crashed`` (N,) bool; ``noise`` m, the position error the controller sees, and
  ``wind`` m/s, the air velocity (zeros when there is none);
* updated: ``pos`` m, ``vel`` m/s (world), ``quat`` (4, N) unit quaternions ``(w, x, y, z)``
  body to world, ``omega`` rad/s (body rates), ``root_thrust`` sqrt(N) (each rotor's
  ``sqrt(k_thrust)`` times its speed), ``on_ground`` (N,) bool;
* written: ``wrench`` (4, N), ``[f, tau_x, tau_y, tau_z]`` (N, N m) the rotors make during the
  step (the controller's request while the step runs);
* ``k``: the (SIZE,) vector :func:`constants` makes for one step size.

Invariants kept: no position below ``z = 0``; a drone on the ground that its thrust cannot
lift rests there level and still; crashed or unarmed drones command their rotors to 0. State
values below 1e-150 in magnitude are zeroed as soon as they appear, so that decaying values
(spinning-down rotors, settling rates) never become subnormal numbers, on which the CPU is a
hundred times slower (this replaces the numpy fleet's flush every 64 steps).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numba.np.unsafe.ndarray import to_fixed_tuple

from server.sim.kernels.jit import kernel
from server.sim.quadrotor import GRAVITY_MPS2, QuadrotorParams

if TYPE_CHECKING:
    from server.sim.vehicles import ControllerGains

# Slots of the constants vector (see constants()); a per-axis quantity takes three, x y z.
KP = 0  # position gain, 1/s
MAX_CORRECTION = 3  # cap on the velocity correction, m/s
KV = 6  # velocity gain, 1/s
KV_DRAG = 9  # velocity gain plus drag over mass (the setpoint velocity's feed-forward), 1/s
NEG_INERTIA = 12  # -J, kg m^2
GYRO = 15  # (J_z - J_y, J_x - J_z, J_y - J_x): omega x J omega per pair of rates, kg m^2
DRAG_DT = 18  # -c dt / m: the drag's velocity change per airspeed in one step
INV_INERTIA_DT = 21  # dt / J, s / (kg m^2)
TWO_MASS = 24  # 2 m, kg (the body axis is kept halved)
TAN_TILT = 25  # tangent of the tilt limit
TWO_ATT_GAIN = 26  # 2 kR, 1/s^2
RATE_GAIN = 27  # kw, 1/s
MAX_ROTOR_THRUST = 28  # N
MOTOR_BLEND = 29  # share of the gap to its command a rotor closes in one step
THRUST_DT = 30  # 2 dt / m: velocity change per newton of thrust along the halved body axis
WEIGHT = 31  # m g, N
DT = 32  # the step, s
GRAVITY_DT = 33  # g dt, m/s
ALLOCATION = 34  # 4 x 4, row-major: wrench [f, tau_x, tau_y, tau_z] to rotor thrusts
MIXER = 50  # 4 x 4, row-major: rotor thrusts to the wrench
SIZE = 66

MIN_LIFT_MPS2 = 0.3 * GRAVITY_MPS2  # the least vertical acceleration the controller asks for
TINY = 1e-150  # state values below this are zeroed
SERIES_LIMIT = 2.5e-3  # largest (t/2)^2 for the Taylor series of the attitude update
#: Taylor coefficients in powers of h2 = (t/2)^2 of cos(t/2) and of sin(t/2)/t
COS_HALF = (1.0, -0.5, 1.0 / 24, -1.0 / 720)
SINC_HALF = (0.5, -1.0 / 12, 1.0 / 240, -1.0 / 10080)


def constants(params: QuadrotorParams, gains: ControllerGains, dt_s: float) -> np.ndarray:
    """The constants vector (slots above) for drones ``params`` flown by ``gains`` in steps
    of ``dt_s`` seconds."""
    k = np.zeros(SIZE)
    j = np.asarray(params.inertia_kgm2, dtype=np.float64)
    drag_per_kg = np.asarray(params.drag_coeff, dtype=np.float64) / params.mass_kg
    k[KP:KP + 3] = gains.pos_p_per_s
    k[MAX_CORRECTION:MAX_CORRECTION + 3] = gains.max_correction_mps
    k[KV:KV + 3] = gains.vel_p_per_s
    k[KV_DRAG:KV_DRAG + 3] = np.asarray(gains.vel_p_per_s) + drag_per_kg
    k[NEG_INERTIA:NEG_INERTIA + 3] = -j
    k[GYRO:GYRO + 3] = (j[2] - j[1], j[0] - j[2], j[1] - j[0])
    k[DRAG_DT:DRAG_DT + 3] = drag_per_kg * -dt_s
    k[INV_INERTIA_DT:INV_INERTIA_DT + 3] = (1.0 / j) * dt_s
    k[TWO_MASS] = 2.0 * params.mass_kg
    k[TAN_TILT] = np.tan(gains.max_tilt_rad)
    k[TWO_ATT_GAIN] = 2.0 * gains.att_p_per_s2
    k[RATE_GAIN] = gains.rate_d_per_s
    k[MAX_ROTOR_THRUST] = params.max_rotor_thrust_n
    k[MOTOR_BLEND] = 1.0 - np.exp(-dt_s / params.motor_time_constant_s)
    k[THRUST_DT] = 2.0 * dt_s / params.mass_kg
    k[WEIGHT] = params.weight_n
    k[DT] = dt_s
    k[GRAVITY_DT] = GRAVITY_MPS2 * dt_s
    k[ALLOCATION:ALLOCATION + 16] = params.allocation.ravel()
    k[MIXER:MIXER + 16] = params.mixer.ravel()
    return k


@kernel
def step_quadrotors(k: np.ndarray, sp_pos: np.ndarray, sp_vel: np.ndarray, sp_acc: np.ndarray,
                    armed: np.ndarray, crashed: np.ndarray, noise: np.ndarray, wind: np.ndarray,
                    pos: np.ndarray, vel: np.ndarray, quat: np.ndarray, omega: np.ndarray,
                    root_thrust: np.ndarray, wrench: np.ndarray, on_ground: np.ndarray,
                    renormalise: bool) -> None:
    """Advance every drone by one step of ``k[DT]`` seconds (in place); with ``renormalise``
    the attitude quaternions are scaled back to unit length (one Newton step)."""
    c = to_fixed_tuple(k, SIZE)  # scalars, not memory the loops might alias (see above)
    _command(c, sp_pos, sp_vel, sp_acc, noise, pos, vel, quat, omega, wrench)
    _spin_rotors(c, _matrix(k, ALLOCATION), _matrix(k, MIXER), armed, crashed, root_thrust,
                 wrench)
    _move(c, wind, wrench, quat, pos, vel, on_ground)
    if _turn(c, wrench, on_ground, omega, quat, renormalise):
        _turn_fast(c, quat, omega, renormalise)


@kernel
def _command(k, sp_pos, sp_vel, sp_acc, noise, pos, vel, quat, omega, wanted):
    """The controller: the wrench ``(f, tau_x, tau_y, tau_z)`` (N, N m) each drone asks for,
    into ``wanted`` (4, N)."""
    for i in range(pos.shape[1]):
        v = (vel[0, i], vel[1, i], vel[2, i])
        q = (quat[0, i], quat[1, i], quat[2, i], quat[3, i])
        w = (omega[0, i], omega[1, i], omega[2, i])
        error = (sp_pos[0, i] - (pos[0, i] + noise[0, i]), sp_pos[1, i] - (pos[1, i] + noise[1, i]),
                 sp_pos[2, i] - (pos[2, i] + noise[2, i]))  # as the drone sees it
        acc = _acceleration(k, error, v, (sp_vel[0, i], sp_vel[1, i], sp_vel[2, i]),
                            (sp_acc[0, i], sp_acc[1, i], sp_acc[2, i]))
        acc = _tilt_limited(k, acc)
        h = _half_body_z(q)
        wanted[0, i] = k[TWO_MASS] * (acc[0] * h[0] + acc[1] * h[1] + acc[2] * h[2])  # m a . b3
        wanted[1, i], wanted[2, i], wanted[3, i] = _torque(k, acc, q, w, _gyro(k, w))


@kernel
def _spin_rotors(k, allocation, mixer, armed, crashed, root_thrust, wrench):
    """Allocate the ``wrench`` (4, N) each drone asks for to its rotors (``allocation``, a
    4 x 4 matrix as a tuple of rows), lag them towards it (``root_thrust``, motors off:
    towards 0) and replace it by the wrench the rotors make (``mixer``)."""
    for i in range(root_thrust.shape[1]):
        wanted = (wrench[0, i], wrench[1, i], wrench[2, i], wrench[3, i])
        powered = armed[i] and not crashed[i]
        roots = (_lag_rotor(k, _dot4(allocation[0], wanted), powered, root_thrust[0, i]),
                 _lag_rotor(k, _dot4(allocation[1], wanted), powered, root_thrust[1, i]),
                 _lag_rotor(k, _dot4(allocation[2], wanted), powered, root_thrust[2, i]),
                 _lag_rotor(k, _dot4(allocation[3], wanted), powered, root_thrust[3, i]))
        root_thrust[0, i], root_thrust[1, i] = _flushed(roots[0]), _flushed(roots[1])
        root_thrust[2, i], root_thrust[3, i] = _flushed(roots[2]), _flushed(roots[3])
        thrusts = (roots[0] * roots[0], roots[1] * roots[1], roots[2] * roots[2],
                   roots[3] * roots[3])
        wrench[0, i], wrench[1, i] = _dot4(mixer[0], thrusts), _dot4(mixer[1], thrusts)
        wrench[2, i], wrench[3, i] = _dot4(mixer[2], thrusts), _dot4(mixer[3], thrusts)


@kernel
def _move(k, wind, wrench, quat, pos, vel, on_ground):
    """Semi-implicit Euler for the velocities and positions under the thrust the rotors make
    (``wrench[0]``), drag and gravity; then the ground contact."""
    for i in range(pos.shape[1]):
        f = wrench[0, i]
        v = (vel[0, i], vel[1, i], vel[2, i])
        h = _half_body_z((quat[0, i], quat[1, i], quat[2, i], quat[3, i]))
        v, p = _translate(k, h, f, v, (v[0] - wind[0, i], v[1] - wind[1, i], v[2] - wind[2, i]),
                          (pos[0, i], pos[1, i], pos[2, i]))
        down = p[2] <= 0.0
        rest = down and not _lifting(k, f, h)
        pos[0, i], pos[1, i] = _flushed(p[0]), _flushed(p[1])
        pos[2, i] = 0.0 if down else _flushed(p[2])
        vel[0, i] = 0.0 if rest else _flushed(v[0])
        vel[1, i] = 0.0 if rest else _flushed(v[1])
        vel[2, i] = 0.0 if rest else _flushed(max(v[2], 0.0) if down else v[2])
        on_ground[i] = down


@kernel
def _turn(k, wrench, on_ground, omega, quat, renormalise):
    """Euler's equations for the body rates under the torque the rotors make (``wrench[1:]``)
    and the attitude update, by the Taylor series, of every drone that turns at most 0.1 rad
    this step; a drone resting on the ground is made level, with zero rates. Returns how many
    drones turn faster: :func:`_turn_fast` updates their attitude."""
    fast = 0
    for i in range(quat.shape[1]):
        q = (quat[0, i], quat[1, i], quat[2, i], quat[3, i])
        w = (omega[0, i], omega[1, i], omega[2, i])
        w = _accelerate_rates(k, (wrench[1, i], wrench[2, i], wrench[3, i]), _gyro(k, w), w)
        rest = on_ground[i] and not _lifting(k, wrench[0, i], _half_body_z(q))  # as in _move
        w = (0.0, 0.0, 0.0) if rest else (_flushed(w[0]), _flushed(w[1]), _flushed(w[2]))
        omega[0, i], omega[1, i], omega[2, i] = w
        turn = (w[0] * k[DT], w[1] * k[DT], w[2] * k[DT])
        h2 = _half_angle2(turn)
        slow = h2 <= SERIES_LIMIT
        c = ((h2 * COS_HALF[3] + COS_HALF[2]) * h2 + COS_HALF[1]) * h2 + COS_HALF[0]
        s = ((h2 * SINC_HALF[3] + SINC_HALF[2]) * h2 + SINC_HALF[1]) * h2 + SINC_HALF[0]
        q = _rotated(q, c, turn, s, renormalise) if slow else q
        q = (1.0, 0.0, 0.0, 0.0) if rest else q
        quat[0, i], quat[1, i] = _flushed(q[0]), _flushed(q[1])
        quat[2, i], quat[3, i] = _flushed(q[2]), _flushed(q[3])
        fast += not slow
    return fast


@kernel
def _lifting(k, f, h):
    """Whether thrust ``f`` (N) along the body axis (``h`` is half of it) lifts the drone."""
    return 2.0 * f * h[2] > k[WEIGHT]


@kernel
def _gyro(k, w):
    """``omega x J omega`` (N m) for the body rates ``w`` (rad/s) and the diagonal inertia."""
    return (k[GYRO] * (w[1] * w[2]), k[GYRO + 1] * (w[2] * w[0]), k[GYRO + 2] * (w[0] * w[1]))


@kernel
def _half_body_z(q):
    """Half the body z axis in the world frame (the third column of R(q) over 2)."""
    qw, qx, qy, qz = q
    return (qx * qz + qw * qy, qy * qz - qw * qx, 0.5 - (qx * qx + qy * qy))


@kernel
def _acceleration(k, error, v, sp_vel, sp_acc):
    """The acceleration command (m/s^2, gravity included, before the tilt limit) for the
    position ``error`` (m), velocity ``v`` and setpoint velocity and acceleration."""
    return (_axis_acceleration(error[0], v[0], sp_vel[0], sp_acc[0], k[KP], k[MAX_CORRECTION],
                               k[KV], k[KV_DRAG]),
            _axis_acceleration(error[1], v[1], sp_vel[1], sp_acc[1], k[KP + 1],
                               k[MAX_CORRECTION + 1], k[KV + 1], k[KV_DRAG + 1]),
            _axis_acceleration(error[2], v[2], sp_vel[2], sp_acc[2], k[KP + 2],
                               k[MAX_CORRECTION + 2], k[KV + 2], k[KV_DRAG + 2]) + GRAVITY_MPS2)


@kernel
def _axis_acceleration(error, vel, sp_vel, sp_acc, kp, max_correction, kv, kv_drag):
    """One axis of ``Kv (v_c - v) + sp_acc + (c/m) sp_vel`` with ``v_c = sp_vel + clip(Kp
    error)`` (``kv_drag`` is ``Kv + c/m``)."""
    correction = max(min(error * kp, max_correction), -max_correction)
    return ((correction - vel) * kv + kv_drag * sp_vel) + sp_acc


@kernel
def _tilt_limited(k, acc):
    """The acceleration command ``acc`` (m/s^2, gravity included) with at least 0.3 g upwards
    and its horizontal part shrunk to the tilt limit, and its norm: ``(a_x, a_y, a_z, |a|)``."""
    ax, ay, az = acc
    az = max(az, MIN_LIFT_MPS2)
    horizontal2 = ax * ax + ay * ay
    cap = k[TAN_TILT] * az
    cap *= cap
    if horizontal2 > cap:  # (> 0 then)
        shrink2 = cap / horizontal2
        shrink = math.sqrt(shrink2)
        ax *= shrink
        ay *= shrink
        horizontal2 *= shrink2
    return ax, ay, az, math.sqrt(horizontal2 + az * az)


@kernel
def _torque(k, acc, q, w, gyro):
    """The torque ``J (-kR e_R - kw omega) + omega x J omega`` (N m, body axes), ``e_R`` the
    attitude error to ``q_d``, the smallest rotation taking the vertical to the commanded
    acceleration ``acc = (a_x, a_y, a_z, |a|)``."""
    ax, ay, az, norm = acc
    qw, qx, qy, qz = q
    # q_d = (|a| + a_z, -a_y, a_x, 0) / sqrt(2 |a| (|a| + a_z))
    dw = norm + az
    scale = math.sqrt(0.5 / (norm * dw))
    dw *= scale
    nx = ay * scale  # q_d's x component is -nx
    dy = ax * scale
    # q_e = conj(q_d) q and e_R = 2 w_e v_e
    gain = ((dw * qw - nx * qx) + dy * qy) * k[TWO_ATT_GAIN]
    e = ((dw * qx + qw * nx) - dy * qz, (dw * qy - qw * dy) - nx * qz,
         (dw * qz + dy * qx) + nx * qy)
    return ((e[0] * gain + k[RATE_GAIN] * w[0]) * k[NEG_INERTIA] + gyro[0],
            (e[1] * gain + k[RATE_GAIN] * w[1]) * k[NEG_INERTIA + 1] + gyro[1],
            (e[2] * gain + k[RATE_GAIN] * w[2]) * k[NEG_INERTIA + 2] + gyro[2])


@kernel
def _lag_rotor(k, thrust, powered, root):
    """A rotor's new root thrust (sqrt(N)) from ``root``: its command is the square root of
    the ``thrust`` (N) allocated to it, saturated to [0, max] (0 when not ``powered``), which
    it follows with the first-order lag."""
    command = math.sqrt(min(max(thrust, 0.0), k[MAX_ROTOR_THRUST])) if powered else 0.0
    return root + (command - root) * k[MOTOR_BLEND]


@kernel
def _dot4(row, x):
    """``row . x`` for 4-tuples, summed in index order."""
    return ((row[0] * x[0] + row[1] * x[1]) + row[2] * x[2]) + row[3] * x[3]


@kernel
def _matrix(k, start):
    """The 4 x 4 matrix stored row-major in ``k[start:start + 16]``, as a tuple of rows."""
    return (to_fixed_tuple(k[start:start + 4], 4), to_fixed_tuple(k[start + 4:start + 8], 4),
            to_fixed_tuple(k[start + 8:start + 12], 4),
            to_fixed_tuple(k[start + 12:start + 16], 4))


@kernel
def _translate(k, h, f, v, air, p):
    """Semi-implicit Euler: the velocity (m/s) and position (m) after one step under thrust
    ``f`` (N) along the body axis (``h`` is half of it), drag on the airspeed ``air`` and
    gravity."""
    lift = f * k[THRUST_DT]
    vx = v[0] + (k[DRAG_DT] * air[0] + h[0] * lift)
    vy = v[1] + (k[DRAG_DT + 1] * air[1] + h[1] * lift)
    vz = v[2] + ((k[DRAG_DT + 2] * air[2] + h[2] * lift) - k[GRAVITY_DT])
    return (vx, vy, vz), (p[0] + vx * k[DT], p[1] + vy * k[DT], p[2] + vz * k[DT])


@kernel
def _accelerate_rates(k, tau, gyro, w):
    """The body rates (rad/s) after one step of Euler's equations under the torque ``tau``
    (N m) the rotors make."""
    return (w[0] + (tau[0] - gyro[0]) * k[INV_INERTIA_DT],
            w[1] + (tau[1] - gyro[1]) * k[INV_INERTIA_DT + 1],
            w[2] + (tau[2] - gyro[2]) * k[INV_INERTIA_DT + 2])


@kernel
def _turn_fast(k, quat, omega, renormalise):
    """The attitude update of the drones that turn more than 0.1 rad this step, by sin and
    cos."""
    for i in range(quat.shape[1]):
        turn = (omega[0, i] * k[DT], omega[1, i] * k[DT], omega[2, i] * k[DT])
        h2 = _half_angle2(turn)
        if h2 > SERIES_LIMIT:
            half = math.sqrt(h2)
            q = (quat[0, i], quat[1, i], quat[2, i], quat[3, i])
            turned = _rotated(q, math.cos(half), turn, 0.5 * math.sin(half) / half, renormalise)
            for a in range(4):
                quat[a, i] = _flushed(turned[a])


@kernel
def _half_angle2(turn):
    """``(t/2)^2`` for the rotation vector ``turn`` of length ``t`` (rad)."""
    kx, ky, kz = turn
    return (kx * kx + ky * ky + kz * kz) * 0.25


@kernel
def _rotated(q, c, turn, s, renormalise):
    """``q * (c, s turn)``: the quaternion ``q`` turned by ``exp(turn / 2) = (cos(t/2),
    sin(t/2) turn / t)``, given ``c = cos(t/2)`` and ``s = sin(t/2) / t``; with
    ``renormalise`` scaled back to unit length (one Newton step)."""
    ux, uy, uz = turn[0] * s, turn[1] * s, turn[2] * s
    qw, qx, qy, qz = q
    # q * (c, u) = c q + (-qv . u, qw u + qv x u)
    ow = ((qw * c - qx * ux) - qy * uy) - qz * uz
    ox = ((qx * c + qw * ux) + qy * uz) - qz * uy
    oy = ((qy * c + qw * uy) + qz * ux) - qx * uz
    oz = ((qz * c + qw * uz) + qx * uy) - qy * ux
    norm = 1.5 - 0.5 * (((ow * ow + ox * ox) + oy * oy) + oz * oz) if renormalise else 1.0
    return ow * norm, ox * norm, oy * norm, oz * norm


@kernel
def _flushed(x):
    """``x``, or 0 when it is below :data:`TINY` in magnitude."""
    return x if abs(x) >= TINY else 0.0
