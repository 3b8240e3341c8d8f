"""The drones' bodies: two fidelities behind one interface, every drone stepped at once.

:class:`Fleet` is what the engine drives. Each step it passes the setpoint sampled at the
start of the step (``sp_pos`` m, ``sp_vel`` m/s, ``sp_acc`` m/s^2, each (N,3)) and which
drones have their motors ``armed`` (N,); the fleet advances ``dt_s`` seconds.

* :class:`KinematicFleet` follows the setpoint exactly while it is feasible (the setpoint
  segments already respect the limits) and otherwise closes the gap within the speed and
  acceleration limits. For very large shows.
* :class:`DynamicFleet` is a rigid-body quadrotor per drone with four lagged motors, linear
  drag, gravity and ground contact, flown by a geometric (SE(3)) controller.

Common rules: a drone whose motors are off (not armed, or crashed) falls under gravity and,
once on the ground (``z = 0``), stays there at rest. :meth:`Fleet.crash` turns a drone's motors
off for good. Positions never go below the ground.

Battery (``battery_pct``, 100 when placed): the electrical power is momentum-theory rotor power
for the current total thrust plus avionics (:meth:`QuadrotorParams.power_w`), drawn from
``battery_wh``; avionics draw whenever the drone is not crashed. It is drained every
``BATTERY_EVERY`` steps for the time since the last drain at that moment's thrust. It only
reports, it never limits the flight.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from planner.limits import DroneLimits
from server.sim.disturbances import PositionNoise, Wind
from server.sim.kernels.kinematics import step_kinematic
from server.sim.quadrotor import GRAVITY_MPS2, QuadrotorParams

_EXACT_TOLERANCE_M = 1e-9
_FLUSH_EVERY = 64  # steps between flushes of vanishing state values (see _flush_tiny)
BATTERY_EVERY = 10  # steps between battery updates (see Fleet._account_energy)
_LEVEL = np.array([[1.0], [0.0], [0.0], [0.0]])  # the identity quaternion, as a column


def rotation_matrices(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (3,3,N) of unit quaternions ``q`` (4,N) given as ``(w, x, y, z)``."""
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


class Fleet(ABC):
    """State and bookkeeping common to both fidelities; subclasses implement :meth:`step`.

    Attributes (all numpy arrays over the N drones): ``pos``, ``vel`` (N,3) float64 in m and
    m/s; ``attitude`` (N,3,3) body-to-world rotation matrices; ``crashed``, ``on_ground`` (N,)
    bool; ``battery_pct`` (N,) float64.
    """

    def __init__(self, n: int, params: QuadrotorParams | None = None,
                 limits: DroneLimits | None = None) -> None:
        if n < 0:
            raise ValueError(f"number of drones must be >= 0, got {n}")
        self.n = n
        self.params = params or QuadrotorParams()
        self.limits = limits or DroneLimits()
        # Structure of arrays: one contiguous row per component, fast for elementwise maths.
        self._p = np.zeros((3, n))
        self._v = np.zeros((3, n))
        self._q = np.zeros((4, n))  # attitude quaternion (w, x, y, z), body to world
        self._q[0] = 1.0
        self.crashed = np.zeros(n, dtype=bool)
        self.on_ground = np.ones(n, dtype=bool)
        self.battery_pct = np.full(n, 100.0)
        self._pct_per_joule = 100.0 / (self.params.battery_wh * 3600.0)
        self._steps = 0  # steps taken so far
        self._undrained_s = 0.0  # time since the battery was last drained

    @property
    def pos(self) -> np.ndarray:
        """(N,3) positions, metres (a view: read it, copy it to keep it)."""
        return self._p.T

    @property
    def vel(self) -> np.ndarray:
        """(N,3) velocities, m/s (a view)."""
        return self._v.T

    @property
    def attitude(self) -> np.ndarray:
        """(N,3,3) body-to-world rotation matrices (computed from the quaternions, a copy)."""
        return np.moveaxis(rotation_matrices(self._q), 2, 0)

    @property
    def quaternion(self) -> np.ndarray:
        """(N,4) attitude quaternions ``(w, x, y, z)``, body to world (a view)."""
        return self._q.T

    def _ids(self, ids: np.ndarray) -> np.ndarray:
        ids = np.asarray(ids, dtype=np.intp).reshape(-1)
        if ids.size and (ids.min() < 0 or ids.max() >= self.n):
            raise ValueError(f"drone ids must be in 0..{self.n - 1}, got {ids.tolist()}")
        return ids

    def place(self, ids: np.ndarray, positions: np.ndarray) -> None:
        """Put drones ``ids`` at ``positions`` (k,3), at rest, level, not crashed, full battery."""
        ids = self._ids(ids)
        positions = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
        if not np.all(np.isfinite(positions)):
            raise ValueError("place: positions must be finite")
        self.pos[ids] = positions
        self.pos[ids, 2] = np.maximum(positions[:, 2], 0.0)
        self.vel[ids] = 0.0
        self._q[:, ids] = _LEVEL
        self.crashed[ids] = False
        self.on_ground[ids] = self.pos[ids, 2] <= 0.0
        self.battery_pct[ids] = 100.0

    def crash(self, ids: np.ndarray) -> None:
        """Turn the motors of drones ``ids`` off for good: they fall and stay on the ground."""
        self.crashed[self._ids(ids)] = True

    @abstractmethod
    def step(self, dt_s: float, sp_pos: np.ndarray, sp_vel: np.ndarray, sp_acc: np.ndarray,
             armed: np.ndarray) -> None:
        """Advance every drone by ``dt_s`` seconds towards the setpoints (each (N,3)) given
        for the start of the step; ``armed`` (N,) says whose motors may run."""

    def _account_energy(self, dt_s: float, thrust_n: Callable[[], np.ndarray]) -> None:
        """Count one step; every ``BATTERY_EVERY`` steps drain the battery for the time since
        the last drain at the total thrust ``thrust_n()`` (N,) of this moment (sample and hold:
        far cheaper than every step, and off by much less than the last shown digit)."""
        self._steps += 1
        self._undrained_s += dt_s
        if self._steps % BATTERY_EVERY == 0:
            self._drain_battery(self._undrained_s, thrust_n())
            self._undrained_s = 0.0

    def _drain_battery(self, dt_s: float, thrust_n: np.ndarray) -> None:
        """Draw the power of total thrust ``thrust_n`` (N,) plus avionics for ``dt_s`` seconds."""
        watts = self.params.power_w(thrust_n)
        if self.crashed.any():
            watts[self.crashed] = 0.0
        self.battery_pct -= watts * (dt_s * self._pct_per_joule)
        np.maximum(self.battery_pct, 0.0, out=self.battery_pct)


class KinematicFleet(Fleet):
    """Point masses that fly the setpoint itself whenever it is feasible.

    Each step a drone on its track moves to where the setpoint will be at the end of the step
    (``sp_pos + dt (sp_vel + dt sp_acc / 2)``, exact within one phase of a trapezoidal
    segment, off by at most ``a dt^2 / 2`` across a phase corner; a drone stays on its track
    while no coordinate is off by more than ``a dt^2``). A drone off its setpoint (placed
    elsewhere, or the setpoint jumped) instead closes the gap along the discrete braking curve,
    with its velocity change limited to ``max_accel_mps2 dt`` and its speed (direction kept)
    to the axis limits, until it is back on the track.

    Its thrust, for the battery, is ``m |sp_acc + g|`` while the motors run.
    """

    def __init__(self, n: int, params: QuadrotorParams | None = None,
                 limits: DroneLimits | None = None) -> None:
        super().__init__(n, params, limits)
        self._on_track = np.zeros(n, dtype=bool)

    def step(self, dt_s: float, sp_pos: np.ndarray, sp_vel: np.ndarray, sp_acc: np.ndarray,
             armed: np.ndarray) -> None:
        # (3, N) views; free when the arrays come from SetpointTracks.sample.
        sp_p, sp_v, sp_a = (np.ascontiguousarray(a.T) for a in (sp_pos, sp_vel, sp_acc))
        p, v = self._p, self._v
        powered = armed & ~self.crashed
        track_tol = self.limits.max_accel_mps2 * dt_s * dt_s + _EXACT_TOLERANCE_M
        if step_kinematic(dt_s, track_tol, _EXACT_TOLERANCE_M, GRAVITY_MPS2, sp_p, sp_v, sp_a,
                          powered, self.crashed, p, v, self._on_track, self.on_ground):
            chasing = np.flatnonzero(powered & ~self._on_track)
            self._chase(dt_s, chasing, sp_p[:, chasing] - p[:, chasing], sp_v[:, chasing],
                        sp_a[:, chasing])

        def thrust() -> np.ndarray:
            ax, ay, az = sp_a
            lift = az + GRAVITY_MPS2
            return np.sqrt(ax * ax + ay * ay + lift * lift) * (self.params.mass_kg * powered)

        self._account_energy(dt_s, thrust)

    def _chase(self, dt_s: float, ids: np.ndarray, err: np.ndarray, sp_v: np.ndarray,
               sp_a: np.ndarray) -> None:
        """Move drones ``ids`` (errors, setpoint velocities and accelerations (3, k)) towards
        their setpoints, and onto the ground rather than into it."""
        lim = self.limits
        gap = np.sqrt((err * err).sum(axis=0))
        # Approach at the highest speed from which the drone can still stop at the gap's end
        # in whole steps of braking at the limit (the discrete-time braking curve).
        brake = lim.max_accel_mps2 * dt_s
        speed = brake * (np.sqrt(0.25 + 2.0 * gap / (brake * dt_s)) - 0.5)
        closing = np.minimum(1.0 / dt_s, speed / gap)
        old = self._v[:, ids]
        change = sp_v + dt_s * sp_a + err * closing - old
        size = np.sqrt((change * change).sum(axis=0))
        change *= np.minimum(1.0, brake / np.maximum(size, 1e-300))
        vel = old + change
        # Scale the whole velocity (keeping its direction) until every axis is within limits.
        vertical = np.where(vel[2] > 0, lim.max_speed_up_mps, lim.max_speed_down_mps)
        factor = np.minimum(lim.max_speed_horizontal_mps
                            / np.maximum(np.hypot(vel[0], vel[1]), 1e-300),
                            vertical / np.maximum(np.abs(vel[2]), 1e-300))
        vel *= np.minimum(1.0, factor)
        self._p[:, ids] += vel * dt_s
        self._v[:, ids] = vel
        down = self._p[2, ids] <= 0.0  # the ground: nothing below z = 0, no moving down into it
        self.on_ground[ids] = down
        self._p[2, ids[down]] = 0.0
        self._v[:, ids[down & (vel[2] < 0)]] = 0.0


@dataclass(frozen=True)
class ControllerGains:
    """Gains of the cascaded geometric controller (per axis x, y, z where there are three).

    Position error -> velocity correction (``pos_p_per_s``), capped at ``max_correction_mps``;
    velocity error -> acceleration (``vel_p_per_s``); the acceleration's horizontal part is
    capped so the drone tilts at most ``max_tilt_rad``. Attitude error ``e_R`` (Lee et al.'s
    SE(3) error) -> angular acceleration ``-att_p_per_s2 e_R - rate_d_per_s omega``.

    The attitude gains place the closed loop, with the 20 ms motor lag, at a real pole near
    22 rad/s and a pair at 20 rad/s with damping 0.7. The translational loops are equivalent to
    a PD law on the position that is critically damped at 4 rad/s horizontally
    (``kp kv = 16``, ``kv = 8``) and 5 rad/s vertically, well inside the attitude loop.
    There is no integral term: with the drag feed-forward the model has no steady error in
    still air, and a steady wind ``w`` shifts a hovering drone by ``c w / (m kp kv)`` (about
    0.14 m horizontally in 5 m/s of wind).
    """

    pos_p_per_s: tuple[float, float, float] = (2.0, 2.0, 2.5)
    max_correction_mps: tuple[float, float, float] = (3.0, 3.0, 2.0)
    vel_p_per_s: tuple[float, float, float] = (8.0, 8.0, 10.0)
    max_tilt_rad: float = 0.8
    att_p_per_s2: float = 176.0
    rate_d_per_s: float = 20.3


class DynamicFleet(Fleet):
    """Rigid-body quadrotors with lagged motors, flown by a cascaded geometric controller.

    State per drone: position, velocity (world), attitude quaternion ``q`` (body to world),
    body rates ``omega`` and four rotor speeds. One :meth:`step` of ``dt_s`` seconds (200 Hz or
    faster is intended):

    1. Controller, from the (optionally noisy) position and the true velocity and attitude:
       velocity command ``v_c = sp_vel + clip(Kp e)``; acceleration
       ``a = Kv (v_c - v) + sp_acc + (c/m) sp_vel + g z`` (drag feed-forward), tilt-limited;
       collective thrust ``f = m a . b3``; desired attitude ``q_d``: the smallest rotation
       taking the vertical to ``a/|a|`` (so a hovering drone holds zero yaw); attitude error
       ``e_R = 2 w_e v_e`` of ``q_e = conj(q_d) q``, which equals Lee et al.'s
       ``vee(Rd^T R - R^T Rd) / 2 = sin(angle) axis``; torque
       ``J (-kR e_R - kw omega) + omega x J omega`` (Lee, Leok & McClamroch 2010).
    2. Allocation to rotor thrusts through the inverse mixer, saturated to [0, max], turned to
       rotor speed commands; each rotor follows its command with a first-order lag (exact
       exponential discretisation of the time constant). Motors off: command 0.
    3. Dynamics: thrust along the body z axis ``b3``, linear drag ``-c (v - wind)`` in world
       axes, gravity; Euler's equations with the diagonal inertia. Semi-implicit Euler for the
       velocities and positions, the exponential map for the attitude.
    4. Ground contact: nothing goes below ``z = 0``; a drone on the ground whose thrust cannot
       lift it rests there level and still.

    Internally the state is structure-of-arrays, (3, N) per vector and (4, N) for ``q``, and
    per-axis constants are stored as full (3, N) arrays: numpy is several times faster on
    equal-shaped contiguous operands than when it has to broadcast.
    """

    def __init__(self, n: int, params: QuadrotorParams | None = None,
                 limits: DroneLimits | None = None, gains: ControllerGains | None = None,
                 wind: Wind | None = None, noise: PositionNoise | None = None) -> None:
        super().__init__(n, params, limits)
        self.gains = gains or ControllerGains()
        self.wind = wind
        self.noise = noise
        q, g = self.params, self.gains
        # Rotor state in "root thrust" units, sqrt(k_thrust) * rotor speed (sqrt(N)): the lag is
        # the same as on the rotor speed, and the thrust is simply its square.
        self._root_thrust = np.zeros((4, n))
        self.thrust_n = np.zeros(n)  # total thrust of the four rotors after the last step
        # body rates in rows 0..2; rows 3, 4 repeat rows 0, 1 (refreshed each step) so that
        # omega x J omega is one product of shifted rows
        self._omega_rows = np.zeros((5, n))
        self._omega = self._omega_rows[:3]
        self._wanted = np.zeros((4, n))  # the controller's wrench [f, tau_x, tau_y, tau_z]
        self._wrench = np.zeros((4, n))  # the wrench the rotors make
        self._half_b3 = np.zeros((3, n))  # half the body z axis in the world frame

        def full(values: np.ndarray | tuple[float, ...]) -> np.ndarray:
            return np.repeat(np.asarray(values, dtype=np.float64).reshape(3, 1), n, axis=1)

        j = np.asarray(q.inertia_kgm2)
        self._neg_inertia = full(-j)
        self._inv_inertia = full(1.0 / j)
        # (omega x J omega)_x = (J_z - J_y) omega_y omega_z, and so on round the axes
        self._gyro_coeff = full((j[2] - j[1], j[0] - j[2], j[1] - j[0]))
        self._gyro = np.zeros((3, n))
        drag_per_kg = np.asarray(q.drag_coeff) / q.mass_kg
        self._drag_per_kg = full(drag_per_kg)
        self._kp = full(g.pos_p_per_s)
        self._kv = full(g.vel_p_per_s)
        self._kv_plus_drag = full(np.asarray(g.vel_p_per_s) + drag_per_kg)
        self._max_correction = full(g.max_correction_mps)
        self._min_correction = -self._max_correction
        self._tan_tilt = float(np.tan(g.max_tilt_rad))
        self._dt_s = 0.0  # the step the constants below are scaled for
        self._drag_dt = np.zeros((3, n))
        self._inv_inertia_dt = np.zeros((3, n))
        self._motor_blend = 0.0  # share of the gap to its command a rotor closes in a step

    @property
    def rotor_speed_radps(self) -> np.ndarray:
        """(4, N) rotor speeds, rad/s (computed, a copy)."""
        return self._root_thrust / np.sqrt(self.params.thrust_coeff)

    @property
    def body_rates(self) -> np.ndarray:
        """(N,3) body angular velocity, rad/s (a view)."""
        return self._omega.T

    def place(self, ids: np.ndarray, positions: np.ndarray) -> None:
        super().place(ids, positions)
        ids = self._ids(ids)
        self._root_thrust[:, ids] = 0.0
        self.thrust_n[ids] = 0.0
        self._omega[:, ids] = 0.0
        self._wrench[:, ids] = 0.0

    def step(self, dt_s: float, sp_pos: np.ndarray, sp_vel: np.ndarray, sp_acc: np.ndarray,
             armed: np.ndarray) -> None:
        powered = armed & ~self.crashed
        if dt_s != self._dt_s:  # constants scaled by the step, recomputed when it changes
            self._scale_constants(dt_s)
        w, gyro = self._omega_rows, self._gyro
        np.copyto(w[3:], w[:2])
        # omega x J omega, (3, N), for a diagonal J: rows (wy wz, wz wx, wx wy) * coefficients
        np.multiply(w[1:4], w[2:5], out=gyro)
        gyro *= self._gyro_coeff
        self._update_half_b3()
        self._control(np.ascontiguousarray(sp_pos.T), np.ascontiguousarray(sp_vel.T),
                      np.ascontiguousarray(sp_acc.T), gyro)
        self._spin_rotors(dt_s, powered)
        self._integrate(dt_s, gyro)
        self._touch_ground()
        self._account_energy(dt_s, lambda: self.thrust_n)
        if self._steps % _FLUSH_EVERY == 0:
            self._flush_tiny()

    def _scale_constants(self, dt_s: float) -> None:
        self._dt_s = dt_s
        self._drag_dt = self._drag_per_kg * -dt_s
        self._inv_inertia_dt = self._inv_inertia * dt_s
        self._motor_blend = float(1.0 - np.exp(-dt_s / self.params.motor_time_constant_s))

    def _flush_tiny(self) -> None:
        """Zero state values below 1e-150 (spinning-down rotors, settled rates) before they
        decay into subnormal numbers, on which the CPU is a hundred times slower."""
        for arr in (self._v, self._q, self._omega, self._root_thrust, self._wrench):
            arr[np.abs(arr) < 1e-150] = 0.0

    def _update_half_b3(self) -> None:
        """Half the body z axis in the world frame (the third column of R(q) over 2); the
        factor 2 is folded into the constants where it is used."""
        qw, qx, qy, qz = self._q
        h = self._half_b3
        np.multiply(qx, qz, out=h[0])
        h[0] += qw * qy
        np.multiply(qy, qz, out=h[1])
        h[1] -= qw * qx
        np.multiply(qx, qx, out=h[2])
        h[2] += qy * qy
        np.subtract(0.5, h[2], out=h[2])

    def _control(self, sp_p: np.ndarray, sp_v: np.ndarray, sp_a: np.ndarray,
                 gyro: np.ndarray) -> None:
        """Write the wrench the controller asks for, ``[f, tau_x, tau_y, tau_z]``, to _wanted."""
        q, g, h, out = self.params, self.gains, self._half_b3, self._wanted
        seen = self._p if self.noise is None else self._p + self.noise.sample()
        acc = sp_p - seen
        acc *= self._kp
        np.minimum(acc, self._max_correction, out=acc)
        np.maximum(acc, self._min_correction, out=acc)
        acc -= self._v
        acc *= self._kv
        acc += self._kv_plus_drag * sp_v
        acc += sp_a
        ax, ay, az = acc
        az += GRAVITY_MPS2
        np.maximum(az, 0.3 * GRAVITY_MPS2, out=az)
        horizontal2 = ax * ax + ay * ay
        cap = self._tan_tilt * az
        cap *= cap
        if (horizontal2 > cap).any():  # shrink the horizontal part to the tilt limit
            shrink2 = np.minimum(1.0, cap / np.maximum(horizontal2, 1e-300))
            acc[:2] *= np.sqrt(shrink2)
            horizontal2 *= shrink2
        norm = np.sqrt(horizontal2 + az * az)
        np.multiply(ax, h[0], out=out[0])  # f = m a . b3
        out[0] += ay * h[1]
        out[0] += az * h[2]
        out[0] *= 2.0 * q.mass_kg
        # q_d = (|a| + a_z, -a_y, a_x, 0) / sqrt(2 |a| (|a| + a_z)): vertical -> a/|a|.
        dw = norm + az
        scale = np.sqrt(0.5 / (norm * dw))
        dw *= scale
        nx = ay * scale  # q_d's x component is -nx
        dy = ax * scale
        # q_e = conj(q_d) q and e_R = 2 w_e v_e; torque = -J (kR e_R + kw omega) + gyro.
        qw, qx, qy, qz = self._q
        gain = dw * qw - nx * qx + dy * qy
        gain *= 2.0 * g.att_p_per_s2
        tau = out[1:]
        np.multiply(dw, qx, out=tau[0])
        tau[0] += qw * nx
        tau[0] -= dy * qz
        np.multiply(dw, qy, out=tau[1])
        tau[1] -= qw * dy
        tau[1] -= nx * qz
        np.multiply(dw, qz, out=tau[2])
        tau[2] += dy * qx
        tau[2] += nx * qy
        tau *= gain
        tau += g.rate_d_per_s * self._omega
        tau *= self._neg_inertia
        tau += gyro

    def _spin_rotors(self, dt_s: float, powered: np.ndarray) -> None:
        """Allocate, saturate and lag the rotors; leaves the wrench they make in ``_wrench``."""
        q = self.params
        rotor_thrust = q.allocation @ self._wanted
        np.maximum(rotor_thrust, 0.0, out=rotor_thrust)
        np.minimum(rotor_thrust, q.max_rotor_thrust_n, out=rotor_thrust)
        if not powered.all():
            rotor_thrust[:, ~powered] = 0.0
        command = np.sqrt(rotor_thrust, out=rotor_thrust)  # the rotors' root-thrust command
        root = self._root_thrust
        command -= root
        command *= self._motor_blend
        root += command
        np.multiply(root, root, out=command)
        np.matmul(q.mixer, command, out=self._wrench)
        self.thrust_n = self._wrench[0]

    def _integrate(self, dt_s: float, gyro: np.ndarray) -> None:
        f, w = self._wrench, self._omega
        air = self._v if self.wind is None else self._v - self.wind.step(dt_s)
        acc = self._drag_dt * air
        acc += self._half_b3 * (f[0] * (2.0 * dt_s / self.params.mass_kg))
        acc[2] -= GRAVITY_MPS2 * dt_s
        self._v += acc
        np.multiply(self._v, dt_s, out=acc)
        self._p += acc
        spin = f[1:] - gyro
        spin *= self._inv_inertia_dt
        w += spin
        np.multiply(w, dt_s, out=spin)
        self._q = _rotate(self._q, spin, renormalise=self._steps % 16 == 15)

    def _touch_ground(self) -> None:
        contact = self._p[2] <= 0.0
        self.on_ground = contact
        if not contact.any():
            return
        ids = np.flatnonzero(contact)
        self._p[2, ids] = 0.0
        lifting = 2.0 * self.thrust_n[ids] * self._half_b3[2, ids] > self.params.weight_n
        rest = ids[~lifting]
        self._v[:, rest] = 0.0
        self._omega[:, rest] = 0.0
        self._q[:, rest] = _LEVEL
        rising = ids[lifting]
        self._v[2, rising] = np.maximum(self._v[2, rising], 0.0)


#: Taylor coefficients in powers of h2 = (t/2)^2 of cos(t/2) and of sin(t/2)/t
_COS_HALF = (1.0, -0.5, 1.0 / 24, -1.0 / 720)
_SINC_HALF = (0.5, -1.0 / 12, 1.0 / 240, -1.0 / 10080)
#: (largest h2, terms of the series to keep): the first dropped term is below 1e-17 relative
#: (h2^2 / 24 at 1e-8, h2^3 / 720 at 1e-5); up to 2.5e-3 (t = 0.1 rad) all four, accurate
#: to 1e-15
_SERIES_TERMS = ((1e-8, 2), (1e-5, 3), (2.5e-3, 4))


def _series(h2: np.ndarray, coefficients: tuple[float, ...]) -> np.ndarray:
    """``sum_i coefficients[i] h2^i`` (Horner's rule, two numpy calls per term after the
    first)."""
    out = h2 * coefficients[-1]
    for coefficient in coefficients[-2:0:-1]:
        out += coefficient
        out *= h2
    out += coefficients[0]
    return out


def _rotate(q: np.ndarray, k: np.ndarray, renormalise: bool) -> np.ndarray:
    """``q * exp(k / 2)``: quaternions q (4,N) turned by body rotation vectors k (3,N) (rad).

    ``exp(k/2) = (cos(t/2), sin(t/2) k/t)`` with ``t = |k|``. Up to ``t = 0.1`` rad per step
    (20 rad/s at 200 Hz, more than a flying drone turns) the Taylor series to ``t^6`` is used,
    accurate to 1e-15 and much cheaper than sin and cos; beyond, the trigonometric form. When
    every drone turns little (a hovering show) the series stops earlier, as soon as the
    dropped terms are below 1e-17 relative (:data:`_SERIES_TERMS`). With ``renormalise`` the
    result is scaled back to unit length (one Newton step), which bounds rounding drift.
    """
    h2 = (k * k).sum(axis=0)
    h2 *= 0.25  # (t/2)^2
    h2_max = float(h2.max(initial=0.0))
    if h2_max <= _SERIES_TERMS[-1][0]:
        terms = next(n for limit, n in _SERIES_TERMS if h2_max <= limit)
        c = _series(h2, _COS_HALF[:terms])
        s = _series(h2, _SINC_HALF[:terms])
    else:
        half = np.sqrt(h2)
        c = np.cos(half)
        s = 0.5 * np.sin(half) / np.maximum(half, 1e-150)
    u = k * s  # vector part of exp(k/2); its scalar part is c
    ux, uy, uz = u
    qw, qx, qy, qz = q
    # q * (c, u) = c q + (-qv . u, qw u + qv x u)
    out = q * c
    out[0] -= qx * ux
    out[0] -= qy * uy
    out[0] -= qz * uz
    out[1:] += qw * u
    out[1] += qy * uz
    out[1] -= qz * uy
    out[2] += qz * ux
    out[2] -= qx * uz
    out[3] += qx * uy
    out[3] -= qy * ux
    if renormalise:
        out *= 1.5 - 0.5 * (out * out).sum(axis=0)
    return out
