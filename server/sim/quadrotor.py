"""The documented parameters of a typical light-show quadrotor and the quantities derived from them.

Light-show drones are small X-frame quadrotors of about 0.3-1.5 kg (Intel's Shooting Star is
about 0.33 kg; most current show drones are under 1.5 kg) that fly gently: the show limits in
:class:`~planner.limits.DroneLimits` are 8 m/s horizontally and 4 m/s^2. No manufacturer
publishes a full rigid-body parameter set, so we take a published, measured set for a quadrotor
of that class and say exactly what we changed:

* Rigid body, rotor coefficients and geometry: the **AscTec Hummingbird** set in RotorPy
  (``rotorpy/vehicles/hummingbird_params.py``, University of Pennsylvania, which cites the
  UNM thesis and IEEE ICRA 2017 paper listed there): 0.5 kg, 0.17 m arms, measured inertia,
  ``k_eta = 5.57e-6 N/(rad/s)^2`` and ``k_m = 1.36e-7 N m/(rad/s)^2``.
* Thrust-to-weight ratio: RotorPy's ``rotor_speed_max = 1500 rad/s`` would give ~10:1, far more
  than a show drone has. We cap the rotor speed so the drone has **2.25:1**, the value in
  gym-pybullet-drones' ``cf2x.urdf`` (``thrust2weight``), a typical figure for small quads.
* Motor time constant: RotorPy uses an idealised 5 ms. We take a more conservative **20 ms**
  (our choice, not a measurement), which makes the controller's job harder, not easier.
* Linear drag: RotorPy models rotor drag ``k_d = 1.19e-4 kg/rad`` (horizontal) and induced
  inflow ``k_z = 2.32e-4 kg/rad`` (vertical) as forces proportional to rotor speed times
  airspeed. Evaluated for four rotors at the hover rotor speed they give the linear drag
  coefficients used here: about 0.22 N/(m/s) horizontally and 0.44 N/(m/s) vertically.
  (RotorPy's quadratic parasitic drag, ~0.3 N at 8 m/s, is left out: drag is linear here.)
* Energy: momentum-theory hover power of the four 0.10 m rotors (RotorPy's rotor radius) with a
  figure of merit of 0.6, plus 5 W of avionics and LEDs, drawn from a 12 Wh pack (a 3S
  1100 mAh battery): about 19 minutes of hover, in line with show drones' 15-20 minutes.

Frame: body x forward, y left, z up; world x east, y north, z up. Rotor ``i`` sits at
``rotor_xy_m[i]`` and spins in direction ``spin[i]`` (+1: its drag torque is +z).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

GRAVITY_MPS2 = 9.81
AIR_DENSITY_KGPM3 = 1.225

_DIAGONAL = 0.70710678118654752


@dataclass(frozen=True)
class QuadrotorParams:
    """Physical parameters of one quadrotor (SI units). Sources in the module docstring."""

    mass_kg: float = 0.5
    inertia_kgm2: tuple[float, float, float] = (3.65e-3, 3.68e-3, 7.03e-3)
    arm_length_m: float = 0.17
    thrust_coeff: float = 5.57e-6  # N / (rad/s)^2, thrust of one rotor per rotor speed squared
    torque_coeff: float = 1.36e-7  # N m / (rad/s)^2, drag torque of one rotor
    spin: tuple[int, int, int, int] = (1, -1, 1, -1)
    thrust_to_weight: float = 2.25
    motor_time_constant_s: float = 0.02
    drag_coeff: tuple[float, float, float] = field(default=(0.2233, 0.2233, 0.4354))  # N/(m/s)
    rotor_radius_m: float = 0.10
    figure_of_merit: float = 0.6
    avionics_power_w: float = 5.0
    battery_wh: float = 12.0

    def __post_init__(self) -> None:
        for name in ("mass_kg", "arm_length_m", "thrust_coeff", "torque_coeff",
                     "motor_time_constant_s", "rotor_radius_m", "figure_of_merit", "battery_wh"):
            if not getattr(self, name) > 0:
                raise ValueError(f"QuadrotorParams.{name} must be > 0, got {getattr(self, name)}")
        if not self.thrust_to_weight > 1:
            raise ValueError("QuadrotorParams.thrust_to_weight must be > 1 or the drone cannot fly")

    @property
    def weight_n(self) -> float:
        return self.mass_kg * GRAVITY_MPS2

    @property
    def max_rotor_thrust_n(self) -> float:
        """Thrust of one rotor at full speed."""
        return self.thrust_to_weight * self.weight_n / 4.0

    @property
    def max_rotor_speed_radps(self) -> float:
        return float(np.sqrt(self.max_rotor_thrust_n / self.thrust_coeff))

    @property
    def hover_rotor_speed_radps(self) -> float:
        return float(np.sqrt(self.weight_n / 4.0 / self.thrust_coeff))

    @cached_property
    def rotor_xy_m(self) -> np.ndarray:
        """(4,2) rotor positions in the body frame, X layout (front-left, front-right, ...)."""
        d = self.arm_length_m * _DIAGONAL
        return np.array([[d, d], [d, -d], [-d, -d], [-d, d]])

    @cached_property
    def mixer(self) -> np.ndarray:
        """(4,4) matrix taking rotor thrusts (N) to ``[collective thrust, tau_x, tau_y, tau_z]``."""
        x, y = self.rotor_xy_m[:, 0], self.rotor_xy_m[:, 1]
        yaw = np.asarray(self.spin, dtype=np.float64) * (self.torque_coeff / self.thrust_coeff)
        return np.stack([np.ones(4), y, -x, yaw])

    @cached_property
    def allocation(self) -> np.ndarray:
        """(4,4) inverse of :attr:`mixer`: wrench ``[f, tau_x, tau_y, tau_z]`` to rotor thrusts."""
        return np.linalg.inv(self.mixer)

    @property
    def hover_power_w(self) -> float:
        """Electrical power to hover (momentum theory over the figure of merit, plus avionics)."""
        return self.power_w(self.weight_n)

    def power_w(self, thrust_n: np.ndarray | float) -> np.ndarray | float:
        """Electrical power (W) at total thrust ``thrust_n`` (N) shared by four rotors."""
        rotors = self.induced_power_per_thrust15 * thrust_n * np.sqrt(thrust_n)
        return rotors + self.avionics_power_w

    @property
    def induced_power_per_thrust15(self) -> float:
        """``P = k T^1.5``: ``k = 1 / (FoM sqrt(2 rho A_total))`` with four rotor disks."""
        disk_area = 4.0 * np.pi * self.rotor_radius_m**2
        return float(1.0 / (self.figure_of_merit * np.sqrt(2.0 * AIR_DENSITY_KGPM3 * disk_area)))
