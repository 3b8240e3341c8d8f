"""The dynamic drone model written the straightforward way: one Python object per drone, a loop.

Same parameters (:class:`QuadrotorParams`, :class:`ControllerGains`) and the same equations as
:class:`server.sim.vehicles.DynamicFleet` (see its docstring), but each drone is stepped on its
own with small numpy vectors, as a first implementation would be. ``bench/sim.py`` times it
against the vectorized fleet; ``tests/sim/test_vehicles.py`` checks that both fly the same
trajectory, which shows the speed-up is not bought with a simpler model.

Differences that only touch the last digits: the attitude update uses ``math.sin/cos`` (the
fleet a Taylor series accurate to 1e-15) and renormalises the quaternion every step.
Wind and sensor noise are not modelled here (both are off by default).

Run on its own it times the physics step alone (both fleets, and this loop) as JSON lines:

    .venv/bin/python -m bench.loop_baseline
"""

from __future__ import annotations

import json
import math
import time

import numpy as np

from server.sim.quadrotor import GRAVITY_MPS2, QuadrotorParams
from server.sim.vehicles import BATTERY_EVERY, ControllerGains


class _Drone:
    """One quadrotor: state vectors of shape (3,) / (4,) and the controller, one at a time."""

    def __init__(self, params: QuadrotorParams, gains: ControllerGains) -> None:
        self.q, self.g = params, gains
        self.inertia = np.array(params.inertia_kgm2)
        self.drag_per_kg = np.array(params.drag_coeff) / params.mass_kg
        self.kp = np.array(gains.pos_p_per_s)
        self.kv = np.array(gains.vel_p_per_s)
        self.max_correction = np.array(gains.max_correction_mps)
        self.place(np.zeros(3))
        self.steps = 0
        self.undrained_s = 0.0

    def place(self, position: np.ndarray) -> None:
        self.p = np.array(position, dtype=np.float64)
        self.p[2] = max(self.p[2], 0.0)
        self.v = np.zeros(3)
        self.quat = np.array([1.0, 0.0, 0.0, 0.0])
        self.omega = np.zeros(3)
        self.rotor_speed = np.zeros(4)
        self.thrust = 0.0
        self.on_ground = self.p[2] <= 0.0
        self.crashed = False
        self.battery_pct = 100.0

    def body_z(self) -> np.ndarray:
        w, x, y, z = self.quat
        return np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])

    def step(self, dt: float, sp_p: np.ndarray, sp_v: np.ndarray, sp_a: np.ndarray,
             armed: bool) -> None:
        q, g = self.q, self.g
        powered = armed and not self.crashed
        om = self.omega
        gyro = np.cross(om, self.inertia * om)
        b3 = self.body_z()
        # --- controller
        correction = np.clip(self.kp * (sp_p - self.p), -self.max_correction,
                             self.max_correction)
        acc = self.kv * (sp_v + correction - self.v) + sp_a + self.drag_per_kg * sp_v
        acc[2] = max(acc[2] + GRAVITY_MPS2, 0.3 * GRAVITY_MPS2)
        horizontal = math.hypot(acc[0], acc[1])
        cap = math.tan(g.max_tilt_rad) * acc[2]
        if horizontal > cap:
            acc[:2] *= cap / horizontal
        norm = float(np.linalg.norm(acc))
        thrust = q.mass_kg * float(acc @ b3)
        scale = 1.0 / math.sqrt(2.0 * norm * (norm + acc[2]))
        q_d = np.array([(norm + acc[2]) * scale, -acc[1] * scale, acc[0] * scale, 0.0])
        q_e = _multiply(_conjugate(q_d), self.quat)
        e_r = 2.0 * q_e[0] * q_e[1:]
        torque = -self.inertia * (g.att_p_per_s2 * e_r + g.rate_d_per_s * om) + gyro
        # --- rotors
        rotor_thrust = q.allocation @ np.concatenate([[thrust], torque])
        rotor_thrust = np.clip(rotor_thrust, 0.0, q.max_rotor_thrust_n if powered else 0.0)
        command = np.sqrt(rotor_thrust / q.thrust_coeff)
        lag = 1.0 - math.exp(-dt / q.motor_time_constant_s)
        self.rotor_speed = self.rotor_speed + lag * (command - self.rotor_speed)
        wrench = q.mixer @ (q.thrust_coeff * self.rotor_speed**2)
        self.thrust = float(wrench[0])
        # --- dynamics
        lin = b3 * (wrench[0] / q.mass_kg) - self.drag_per_kg * self.v
        lin[2] -= GRAVITY_MPS2
        self.v = self.v + lin * dt
        self.p = self.p + self.v * dt
        self.omega = om + (wrench[1:] - gyro) / self.inertia * dt
        self.quat = _turn(self.quat, self.omega * dt)
        # --- ground
        self.on_ground = self.p[2] <= 0.0
        if self.on_ground:
            self.p[2] = 0.0
            if self.thrust * b3[2] > q.weight_n:
                self.v[2] = max(self.v[2], 0.0)
            else:
                self.v[:] = 0.0
                self.omega[:] = 0.0
                self.quat = np.array([1.0, 0.0, 0.0, 0.0])
        # --- battery, drained every BATTERY_EVERY steps at that moment's thrust
        self.steps += 1
        self.undrained_s += dt
        if self.steps % BATTERY_EVERY == 0:
            watts = 0.0 if self.crashed else q.power_w(self.thrust)
            used = watts * self.undrained_s * 100.0 / (3600.0 * q.battery_wh)
            self.battery_pct = max(self.battery_pct - used, 0.0)
            self.undrained_s = 0.0


def _conjugate(a: np.ndarray) -> np.ndarray:
    return np.array([a[0], -a[1], -a[2], -a[3]])


def _multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of two quaternions ``(w, x, y, z)``."""
    w = a[0] * b[0] - a[1:] @ b[1:]
    v = a[0] * b[1:] + b[0] * a[1:] + np.cross(a[1:], b[1:])
    return np.concatenate([[w], v])


def _turn(quat: np.ndarray, k: np.ndarray) -> np.ndarray:
    """``quat * exp(k/2)`` for a body rotation vector ``k`` (rad), renormalised."""
    angle = float(np.linalg.norm(k))
    if angle == 0.0:
        return quat
    turn = np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * k / angle])
    out = _multiply(quat, turn)
    return out / np.linalg.norm(out)


class LoopFleet:
    """``n`` :class:`_Drone` objects behind the :class:`~server.sim.vehicles.Fleet` calls."""

    def __init__(self, n: int, params: QuadrotorParams | None = None,
                 gains: ControllerGains | None = None) -> None:
        params, gains = params or QuadrotorParams(), gains or ControllerGains()
        self.drones = [_Drone(params, gains) for _ in range(n)]

    @property
    def pos(self) -> np.ndarray:
        return np.array([d.p for d in self.drones])

    @property
    def vel(self) -> np.ndarray:
        return np.array([d.v for d in self.drones])

    @property
    def battery_pct(self) -> np.ndarray:
        return np.array([d.battery_pct for d in self.drones])

    @property
    def thrust_n(self) -> np.ndarray:
        return np.array([d.thrust for d in self.drones])

    def place(self, ids: np.ndarray, positions: np.ndarray) -> None:
        for i, p in zip(np.asarray(ids).reshape(-1), np.asarray(positions).reshape(-1, 3),
                        strict=True):
            self.drones[int(i)].place(p)

    def crash(self, ids: np.ndarray) -> None:
        for i in np.asarray(ids).reshape(-1):
            self.drones[int(i)].crashed = True

    def step(self, dt_s: float, sp_pos: np.ndarray, sp_vel: np.ndarray, sp_acc: np.ndarray,
             armed: np.ndarray) -> None:
        for i, drone in enumerate(self.drones):
            drone.step(dt_s, sp_pos[i], sp_vel[i], sp_acc[i], bool(armed[i]))


def _time_steps(fleet, n: int, dt: float, steps: int) -> float:
    """Seconds per step of ``fleet`` flying ``n`` drones up, then across, then hovering."""
    from server.sim.setpoints import SetpointTracks

    home = np.zeros((n, 3))
    home[:, 0] = 2.0 * (np.arange(n) % 100)
    home[:, 1] = 2.0 * (np.arange(n) // 100)
    tracks = SetpointTracks(n)
    fleet.place(np.arange(n), home)
    tracks.begin(np.arange(n), home, home + [0.0, 0.0, 10.0], 3.0, 0.0)
    armed = np.ones(n, dtype=bool)
    samples = [tracks.sample(k * dt) for k in range(steps + 1)]
    # a fleet that ends each step at the setpoint of the step's end is given that one too
    follows_end = getattr(fleet, "follows_end", False)
    ends = [{"end": sp[:2]} if follows_end else {} for sp in samples[1:]]
    start = time.perf_counter()
    for sp, end in zip(samples[:-1], ends, strict=True):
        fleet.step(dt, *sp, armed, **end)
    return (time.perf_counter() - start) / steps


def main() -> None:
    """Print JSON lines: physics step cost per fleet and size, and the loop's ratio."""
    from server.sim.vehicles import DynamicFleet, KinematicFleet

    runs = [("dynamic", DynamicFleet, n, 1 / 200) for n in (1, 10, 100, 1000)]
    runs += [("kinematic", KinematicFleet, n, 1 / 50) for n in (1000, 10_000, 16_000)]
    runs += [("loop", LoopFleet, n, 1 / 200) for n in (10, 100)]
    per_step = {}
    for name, cls, n, dt in runs:
        steps = 400 if name != "loop" else max(20, 4000 // n)
        per_step[name, n] = min(_time_steps(cls(n), n, dt, steps) for _ in range(3))
        line = {"bench": "physics_step", "fleet": name, "n_drones": n, "rate_hz": 1 / dt,
                "step_us": round(per_step[name, n] * 1e6, 1),
                "realtime_factor_physics_only": round(dt / per_step[name, n], 1)}
        if name == "loop":
            line["dynamic_fleet_speedup"] = round(per_step[name, n] / per_step["dynamic", n], 1)
        print(json.dumps(line), flush=True)


if __name__ == "__main__":
    main()
