"""The drones' bodies: two fidelities behind one interface, every drone stepped at once.

:class:`Fleet` is what the engine drives. Each step it passes the setpoint sampled at the
start of the step (``sp_pos`` m, ``sp_vel`` m/s, ``sp_acc`` m/s^2, each (N,3)) and which
drones have their motors ``armed`` (N,); the fleet advances ``dt_s`` seconds. A fleet whose
:attr:`Fleet.follows_end` is true also takes the setpoint at the end of the step (``end``).

* :class:`KinematicFleet` follows the setpoint exactly while it is feasible (the setpoint
  segments already respect the limits): each step ends at the setpoint's state at the end of
  the step. Otherwise it closes the gap within the speed and acceleration limits. For very
  large shows.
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
from server.sim.kernels import dynamics
from server.sim.kernels.kinematics import step_kinematic
from server.sim.quadrotor import GRAVITY_MPS2, QuadrotorParams

_EXACT_TOLERANCE_M = 1e-9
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

    #: Whether :meth:`step` needs the setpoint at the end of the step too (its ``end``).
    follows_end = False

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
             armed: np.ndarray, holding: np.ndarray | None = None,
             end: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        """Advance every drone by ``dt_s`` seconds towards the setpoints (each (N,3)) given
        for the start of the step; ``armed`` (N,) says whose motors may run.

        ``holding`` (N,) bool, optional, marks drones whose setpoint is the end point of a
        finished segment (at rest, and the same as at the last step unless the drone was still
        on its way to it): a fleet may skip the work for drones at rest there
        (:meth:`SetpointTracks.settled <server.sim.setpoints.SetpointTracks.settled>`).
        ``end`` is the setpoint position and velocity (each (N,3)) at the end of the step,
        required when :attr:`follows_end` is true and not used otherwise.
        """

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

    Each step a drone on its track (no coordinate further than 1 nm from the setpoint at the
    start of the step) ends the step at the setpoint's position and velocity at the end of the
    step (``end``): its motion is the trapezoid sampled at the step times, corners inside a
    step included, so it never exceeds a limit the segments keep. A drone off its setpoint
    (placed elsewhere, knocked down, or the setpoint jumped) instead closes the gap along the
    discrete braking curve, with its velocity change limited to ``max_accel_mps2 dt`` and its
    speed (direction kept) to the axis limits, until it is back on the track.

    Its thrust, for the battery, is ``m |sp_acc + g|`` while the motors run. Drones a step
    would not change (at rest on a ``holding`` setpoint, or motors off on the ground) are
    skipped, with the same result.
    """

    follows_end = True

    def __init__(self, n: int, params: QuadrotorParams | None = None,
                 limits: DroneLimits | None = None) -> None:
        super().__init__(n, params, limits)
        self._on_track = np.zeros(n, dtype=bool)
        self._resting = np.zeros(n, dtype=bool)  # a step changes nothing (kept by the kernel)
        self._not_holding = np.zeros(n, dtype=bool)
        self._lift = np.zeros(n)  # |sp_acc + g| at the last step, m/s^2

    def place(self, ids: np.ndarray, positions: np.ndarray) -> None:
        super().place(ids, positions)
        self._resting[self._ids(ids)] = False

    def step(self, dt_s: float, sp_pos: np.ndarray, sp_vel: np.ndarray, sp_acc: np.ndarray,
             armed: np.ndarray, holding: np.ndarray | None = None,
             end: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        if end is None:
            raise ValueError("KinematicFleet.step needs end=(position, velocity): the setpoint "
                             "at the end of the step, which the drones on their track reach")
        # (3, N) views; free when the arrays come from SetpointTracks.sample.
        sp_p, sp_v, sp_a, end_p, end_v = (np.ascontiguousarray(a.T)
                                          for a in (sp_pos, sp_vel, sp_acc, *end))
        p, v = self._p, self._v
        powered = armed & ~self.crashed
        holding = self._not_holding if holding is None else holding
        if step_kinematic(dt_s, _EXACT_TOLERANCE_M, GRAVITY_MPS2, sp_p, sp_v, sp_a, end_p,
                          end_v, holding, powered, self.crashed, p, v, self._on_track,
                          self.on_ground, self._resting, self._lift):
            chasing = np.flatnonzero(powered & ~self._on_track)
            self._chase(dt_s, chasing, sp_p[:, chasing] - p[:, chasing], sp_v[:, chasing],
                        sp_a[:, chasing])
        self._account_energy(dt_s, lambda: self._lift * (self.params.mass_kg * powered))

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
       velocities and positions, the exponential map for the attitude (renormalised every 16
       steps).
    4. Ground contact: nothing goes below ``z = 0``; a drone on the ground whose thrust cannot
       lift it rests there level and still.

    Steps 1-4 are one compiled call, :func:`server.sim.kernels.dynamics.step_quadrotors`, on
    the structure-of-arrays state ((3, N) per vector, (4, N) for ``q`` and the rotors); the
    wind and the sensor noise are drawn in numpy before it, the battery is drained in numpy
    after it.
    """

    def __init__(self, n: int, params: QuadrotorParams | None = None,
                 limits: DroneLimits | None = None, gains: ControllerGains | None = None,
                 wind: Wind | None = None, noise: PositionNoise | None = None) -> None:
        super().__init__(n, params, limits)
        self.gains = gains or ControllerGains()
        self.wind = wind
        self.noise = noise
        # Rotor state in "root thrust" units, sqrt(k_thrust) * rotor speed (sqrt(N)): the lag is
        # the same as on the rotor speed, and the thrust is simply its square.
        self._root_thrust = np.zeros((4, n))
        self._wrench = np.zeros((4, n))  # [f, tau_x, tau_y, tau_z] the rotors made last step
        self.thrust_n = self._wrench[0]  # total thrust of the four rotors after the last step
        self._omega = np.zeros((3, n))  # body rates, rad/s
        self._calm = np.zeros((3, n))  # the wind and the position error when there are none
        self._dt_s = 0.0  # the step the constants are scaled for
        self._constants = dynamics.constants(self.params, self.gains, self._dt_s)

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
        self._wrench[:, ids] = 0.0
        self._omega[:, ids] = 0.0

    def step(self, dt_s: float, sp_pos: np.ndarray, sp_vel: np.ndarray, sp_acc: np.ndarray,
             armed: np.ndarray, holding: np.ndarray | None = None,
             end: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        # ``holding`` and ``end`` are not used: a rigid body keeps moving (settling, wind, noise)
        if dt_s != self._dt_s:  # constants scaled by the step, recomputed when it changes
            self._dt_s = dt_s
            self._constants = dynamics.constants(self.params, self.gains, dt_s)
        noise = self._calm if self.noise is None else self.noise.sample()
        wind = self._calm if self.wind is None else self.wind.step(dt_s)
        # (3, N) views; free when the arrays come from SetpointTracks.sample.
        sp_p, sp_v, sp_a = (np.ascontiguousarray(a.T, dtype=np.float64)
                            for a in (sp_pos, sp_vel, sp_acc))
        dynamics.step_quadrotors(self._constants, sp_p, sp_v, sp_a,
                                 np.ascontiguousarray(armed, dtype=np.bool_), self.crashed,
                                 noise, wind, self._p, self._v, self._q, self._omega,
                                 self._root_thrust, self._wrench, self.on_ground,
                                 self._steps % 16 == 15)
        self._account_energy(dt_s, lambda: self.thrust_n)
