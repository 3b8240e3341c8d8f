"""The dynamic fleet's compiled step against the numpy formulation it replaced.

:class:`NumpyDynamicFleet` is ``DynamicFleet.step`` as it was written in numpy before the
kernel (commit 2125bd1), kept here only as the reference: same state arrays, same equations,
the attitude update's series cut to the terms the fastest-turning drone needs, and the
every-64-steps flush of vanishing values left out (it only touches values below 1e-150).
"""

from __future__ import annotations

import numpy as np

from server.sim.disturbances import PositionNoise, Wind
from server.sim.quadrotor import GRAVITY_MPS2
from server.sim.setpoints import SetpointTracks
from server.sim.vehicles import DynamicFleet

_LEVEL = np.array([[1.0], [0.0], [0.0], [0.0]])  # the identity quaternion, as a column

#: Taylor coefficients in powers of h2 = (t/2)^2 of cos(t/2) and of sin(t/2)/t
_COS_HALF = (1.0, -0.5, 1.0 / 24, -1.0 / 720)
_SINC_HALF = (0.5, -1.0 / 12, 1.0 / 240, -1.0 / 10080)
#: (largest h2, terms of the series to keep)
_SERIES_TERMS = ((1e-8, 2), (1e-5, 3), (2.5e-3, 4))


def _series(h2: np.ndarray, coefficients: tuple[float, ...]) -> np.ndarray:
    out = h2 * coefficients[-1]
    for coefficient in coefficients[-2:0:-1]:
        out += coefficient
        out *= h2
    out += coefficients[0]
    return out


def _rotate(q: np.ndarray, k: np.ndarray, renormalise: bool) -> np.ndarray:
    """``q * exp(k / 2)`` for quaternions q (4,N) and body rotation vectors k (3,N)."""
    h2 = (k * k).sum(axis=0)
    h2 *= 0.25
    h2_max = float(h2.max(initial=0.0))
    if h2_max <= _SERIES_TERMS[-1][0]:
        terms = next(n for limit, n in _SERIES_TERMS if h2_max <= limit)
        c = _series(h2, _COS_HALF[:terms])
        s = _series(h2, _SINC_HALF[:terms])
    else:
        half = np.sqrt(h2)
        c = np.cos(half)
        s = 0.5 * np.sin(half) / np.maximum(half, 1e-150)
    u = k * s
    ux, uy, uz = u
    qw, qx, qy, qz = q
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


class NumpyDynamicFleet(DynamicFleet):
    """The numpy reference of :meth:`DynamicFleet.step` (see the module docstring)."""

    def step(self, dt_s, sp_pos, sp_vel, sp_acc, armed):
        prm, g = self.params, self.gains
        sp_p, sp_v, sp_a = (np.ascontiguousarray(a.T) for a in (sp_pos, sp_vel, sp_acc))
        j = np.asarray(prm.inertia_kgm2).reshape(3, 1)
        drag_per_kg = (np.asarray(prm.drag_coeff) / prm.mass_kg).reshape(3, 1)
        kp, kv, max_correction = (np.asarray(x, dtype=np.float64).reshape(3, 1)
                                  for x in (g.pos_p_per_s, g.vel_p_per_s, g.max_correction_mps))
        w, p, v = self._omega, self._p, self._v
        gyro = np.array([w[1] * w[2], w[2] * w[0], w[0] * w[1]])
        gyro *= np.array([j[2] - j[1], j[0] - j[2], j[1] - j[0]])
        qw, qx, qy, qz = self._q
        h = np.array([qx * qz + qw * qy, qy * qz - qw * qx, 0.5 - (qx * qx + qy * qy)])
        # controller
        seen = p if self.noise is None else p + self.noise.sample()
        acc = np.maximum(np.minimum((sp_p - seen) * kp, max_correction), -max_correction)
        acc = ((acc - v) * kv + (kv + drag_per_kg) * sp_v) + sp_a
        ax, ay, az = acc
        az += GRAVITY_MPS2
        np.maximum(az, 0.3 * GRAVITY_MPS2, out=az)
        horizontal2 = ax * ax + ay * ay
        cap = float(np.tan(g.max_tilt_rad)) * az
        cap *= cap
        if (horizontal2 > cap).any():
            shrink2 = np.minimum(1.0, cap / np.maximum(horizontal2, 1e-300))
            acc[:2] *= np.sqrt(shrink2)
            horizontal2 *= shrink2
        norm = np.sqrt(horizontal2 + az * az)
        f = (ax * h[0] + ay * h[1] + az * h[2]) * (2.0 * prm.mass_kg)
        dw = norm + az
        scale = np.sqrt(0.5 / (norm * dw))
        dw *= scale
        nx, dy = ay * scale, ax * scale
        gain = (dw * qw - nx * qx + dy * qy) * (2.0 * g.att_p_per_s2)
        e = np.array([dw * qx + qw * nx - dy * qz, dw * qy - qw * dy - nx * qz,
                      dw * qz + dy * qx + nx * qy])
        tau = (e * gain + g.rate_d_per_s * w) * -j + gyro
        # rotors
        rotor = np.clip(prm.allocation @ np.vstack([f, tau]), 0.0, prm.max_rotor_thrust_n)
        rotor[:, ~(armed & ~self.crashed)] = 0.0
        root = self._root_thrust
        root += (np.sqrt(rotor) - root) * float(1.0 - np.exp(-dt_s / prm.motor_time_constant_s))
        wrench = prm.mixer @ (root * root)
        self.thrust_n[:] = wrench[0]
        # integration
        air = v if self.wind is None else v - self.wind.step(dt_s)
        dv = drag_per_kg * -dt_s * air + h * (wrench[0] * (2.0 * dt_s / prm.mass_kg))
        dv[2] -= GRAVITY_MPS2 * dt_s
        v += dv
        p += v * dt_s
        w += (wrench[1:] - gyro) * ((1.0 / j) * dt_s)
        self._q[:] = _rotate(self._q, w * dt_s, renormalise=self._steps % 16 == 15)
        # ground
        contact = p[2] <= 0.0
        self.on_ground[:] = contact
        ids = np.flatnonzero(contact)
        p[2, ids] = 0.0
        lifting = 2.0 * self.thrust_n[ids] * h[2, ids] > prm.weight_n
        rest = ids[~lifting]
        v[:, rest] = 0.0
        w[:, rest] = 0.0
        self._q[:, rest] = _LEVEL
        v[2, ids[lifting]] = np.maximum(v[2, ids[lifting]], 0.0)
        self._account_energy(dt_s, lambda: self.thrust_n)


def _state(fleet: DynamicFleet) -> dict[str, np.ndarray]:
    """Each state variable, drones along the first axis."""
    return {"pos": fleet.pos.copy(), "vel": fleet.vel.copy(), "quat": fleet.quaternion.copy(),
            "rates": fleet.body_rates.copy(), "rotors": fleet.rotor_speed_radps.T,
            "thrust": fleet.thrust_n.copy(), "battery": fleet.battery_pct.copy()}


def test_kernel_step_matches_the_numpy_formulation():
    """A windy, noisy fleet of 61 (not a whole number of vector lanes): on the ground and in
    the air, flying, jumping setpoints (correction clamp and tilt limit), unarmed, crashing,
    tumbling (sin/cos attitude update), and a change of step size two thirds of the way."""
    n, rng = 61, np.random.default_rng(11)
    ids = np.arange(n)
    home = np.column_stack([rng.uniform(-50, 50, n), rng.uniform(-50, 50, n),
                            np.where(ids % 3 == 0, 0.0, rng.uniform(0.5, 20.0, n))])
    goal = home + rng.uniform(-15, 15, (n, 3))
    goal[:, 2] = np.maximum(goal[:, 2], 1.0)  # (resting on z = 0 at hover thrust is a knife edge)
    fleets = [cls(n, wind=Wind(n, (2.0, -1.0, 0.0), gust_std_mps=1.5, seed=3),
                  noise=PositionNoise(n, 0.03, seed=4))
              for cls in (DynamicFleet, NumpyDynamicFleet)]
    tumbling = ids[ids % 7 == 1]  # up to 40 rad/s: 0.2 rad a step, beyond the series
    rates = rng.uniform(-40.0, 40.0, (tumbling.size, 3))
    for fleet in fleets:
        fleet.place(ids, home)
        fleet.body_rates[tumbling] = rates
    tracks = SetpointTracks(n)
    tracks.begin(ids, home, goal, rng.uniform(1.0, 8.0, n), 0.0)
    jumpers = ids[ids % 5 == 2]
    armed = ids % 11 != 4
    worst = {}
    t, dt = 0.0, 0.005
    for k in range(900):
        if k == 100:
            tracks.hold(jumpers, home[jumpers] + [30.0, -20.0, 10.0], t)
        if k == 200:
            for fleet in fleets:
                fleet.crash(ids[ids % 13 == 6])
        if k == 600:
            dt = 0.004
        sp = tracks.sample(t)
        for fleet in fleets:
            fleet.step(dt, *sp, armed)
        t += dt
        new, old = (_state(fleet) for fleet in fleets)
        np.testing.assert_array_equal(fleets[0].on_ground, fleets[1].on_ground)
        for name in new:
            error = np.abs(new[name] - old[name]).reshape(n, -1).max(axis=1)
            worst[name] = np.maximum(worst.get(name, 0.0), error)
    fleet = fleets[0]
    assert fleet.on_ground.any() and not fleet.on_ground.all()
    assert fleet.crashed.sum() >= 4 and fleet.on_ground[fleet.crashed].all()
    # Rounding differences (mixer sums, series or sin/cos) stay in the last digits (measured
    # 7e-15 m); the armed tumbling drones recover on saturated rotors, whose clipping amplifies
    # them to about 1e-10 relative (measured 4e-11 m, 9e-8 rad/s on a rotor).
    scale = {"rotors": 1e3, "battery": 1e2, "thrust": 10.0, "rates": 10.0}
    calm = np.setdiff1d(ids, tumbling)
    for name, error in worst.items():
        assert error[calm].max() <= 1e-12 * scale.get(name, 1.0), (name, error[calm].max())
        assert error.max() <= 1e-8 * scale.get(name, 1.0), (name, error.max())


def test_a_drone_flies_the_same_bits_alone_or_in_a_fleet():
    """Vector lanes and the scalar remainder do the same operations: drone 6 of 11 (a lane)
    flies exactly as a fleet of one (the remainder loop) does."""
    n, ids = 11, np.arange(11)
    home = np.column_stack([3.0 * ids, np.zeros(n), np.where(ids % 2 == 0, 0.0, 5.0)])
    goal = home + [[4.0, -3.0, 6.0]]
    fleet, alone = DynamicFleet(n), DynamicFleet(1)
    tracks, track = SetpointTracks(n), SetpointTracks(1)
    fleet.place(ids, home)
    alone.place([0], home[6:7])
    tracks.begin(ids, home, goal, 5.0, 0.0)
    track.begin([0], home[6:7], goal[6:7], 5.0, 0.0)
    for k in range(400):
        fleet.step(0.005, *tracks.sample(k * 0.005), np.ones(n, dtype=bool))
        alone.step(0.005, *track.sample(k * 0.005), np.ones(1, dtype=bool))
    assert fleet.pos[6, 2] > 1.0  # it flew
    np.testing.assert_array_equal(fleet.pos[6:7], alone.pos)
    np.testing.assert_array_equal(fleet.quaternion[6:7], alone.quaternion)
    np.testing.assert_array_equal(fleet.rotor_speed_radps[:, 6:7], alone.rotor_speed_radps)


def test_spun_down_state_reaches_zero_not_subnormal_numbers():
    """Rotors of drones disarmed in the air spin down geometrically; no state value ever lies
    between 0 and 1e-150 (the kernel zeroes them), and 30 s later the rotors are at 0."""
    fleet, tracks = DynamicFleet(4), SetpointTracks(4)
    home = np.array([[0.0, 0, 2], [2, 0, 2], [4, 0, 2], [6, 0, 2]])
    fleet.place(np.arange(4), home)
    tracks.hold(np.arange(4), home, 0.0)
    armed = np.ones(4, dtype=bool)
    for k in range(6200):
        if k == 200:
            armed[[1, 3]] = False
        fleet.step(0.005, *tracks.sample(k * 0.005), armed)
        state = np.concatenate([fleet.pos.ravel(), fleet.vel.ravel(), fleet.quaternion.ravel(),
                                fleet.body_rates.ravel(), fleet.rotor_speed_radps.ravel()])
        assert np.all((state == 0.0) | (np.abs(state) >= 1e-150)), k
    assert np.all(fleet.rotor_speed_radps[:, ~armed] == 0.0)
    assert np.all(fleet.rotor_speed_radps[:, armed] > 400.0)  # the others still hover


def test_kernel_step_handles_an_empty_fleet():
    fleet, empty = DynamicFleet(0), np.zeros((0, 3))
    fleet.step(0.005, empty, empty, empty, np.zeros(0, dtype=bool))
    assert fleet.pos.shape == (0, 3)
