"""Did the drones keep their flight envelope?  Speed and acceleration checks of a recording.

Everything is judged from the recorded velocities (what the drone did), per drone:

* **speeds**: horizontal ``|(v_x, v_y)|``, climb ``v_z`` and descent ``-v_z`` at every sample,
  against ``DroneLimits`` times the speed allowance.
* **sustained acceleration**: ``|v(t_k+w) - v(t_k)| / (t_k+w - t_k)``, the mean acceleration
  over windows of about :data:`ACCEL_WINDOW_S` (``w`` samples), airborne (neither LANDED nor
  CRASHED) at every sample of the window.  A mean acceleration never exceeds the largest
  instantaneous one, so a show that keeps its limits passes whatever the sample rate, and
  the window averages out what one sample interval would amplify: the rigid-body model's
  tracking overshoot (its acceleration peaks for ~0.1-0.2 s after each step of a trapezoid's
  acceleration while it tilts).  Limit: ``max_accel`` times the sustained allowance.
* **peak acceleration**: the same over one sample interval, against ``max_accel`` times the
  peak allowance: catches velocity jumps (a bounce, a teleport) that a window would dilute.

The allowances depend on what made the recording (:func:`allowances_for`).  A flown rigid body
(``meta["fidelity"] == "dynamic"``, and any recording that does not say) gets
:data:`FLOWN`.  Measured on the flight of tests/planner/test_envelope.py (25 Hz; square
corners, climbs, 8 m/s dashes, a goto replaced in mid-flight) it reaches 1.03x the speed
limits, 1.42x the acceleration limit sustained (at 90-degree corners; below 1.3x on straight
gotos, asserted in tests/sim/test_vehicles.py) and 2.09x at peak.  The kinematic model
(``"kinematic"``) flies the trapezoid itself, sampled, so it gets only the rounding of the
float32 samples, :data:`EXACT`: on that flight it reads 1.00x on every check (it read 1.04x
the descent limit and 2.29x at peak when it extrapolated each step from its start).  A
sampled plan meets the limits themselves too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.chunks import FlightChunk, flight_chunks
from planner.limits import DroneLimits
from planner.recording import Recording

#: A flown drone's speed may exceed its limit by this factor (it tracks the setpoint to 5 %).
SPEED_TRACKING_ALLOWANCE = 1.05
#: Length of the window over which sustained acceleration is judged, s.
ACCEL_WINDOW_S = 0.5
#: Sustained acceleration may exceed ``max_accel_mps2`` by this factor.
SUSTAINED_ACCEL_ALLOWANCE = 1.5
#: Acceleration over one sample interval may exceed ``max_accel_mps2`` by this factor.
PEAK_ACCEL_ALLOWANCE = 2.5
#: What a recording that samples the limited trapezoid itself may exceed every limit by: the
#: rounding of float32 velocities (relative 6e-8; over one interval of 1/400 s or longer, at
#: most 2e-4 of a 4 m/s^2 limit at 8 m/s).
ROUNDING_ALLOWANCE = 1.001


@dataclass(frozen=True)
class Allowances:
    """Factors on the limits that a recording's speeds and accelerations may reach."""

    speed: float
    sustained_accel: float
    peak_accel: float


#: A flown rigid body: tracking overshoot of speed and acceleration (see the module docstring).
FLOWN = Allowances(SPEED_TRACKING_ALLOWANCE, SUSTAINED_ACCEL_ALLOWANCE, PEAK_ACCEL_ALLOWANCE)
#: The kinematic fidelity: the setpoint's trapezoid, sampled (float32 rounding only).
EXACT = Allowances(ROUNDING_ALLOWANCE, ROUNDING_ALLOWANCE, ROUNDING_ALLOWANCE)


def allowances_for(recording: Recording) -> Allowances:
    """:data:`EXACT` for a kinematic recording (``meta["fidelity"]``), else :data:`FLOWN`."""
    return EXACT if recording.meta.get("fidelity") == "kinematic" else FLOWN


@dataclass(frozen=True)
class LimitCheck:
    """One limit and each drone's largest value of what it bounds.

    ``limit`` is the DroneLimits value, ``allowed`` the limit times its allowance (same
    unit); ``peak_per_drone`` (N,) the largest value per drone."""

    key: str  # the DroneLimits field
    name: str  # for people: "horizontal speed"
    unit: str
    limit: float
    allowed: float
    peak_per_drone: np.ndarray

    @property
    def peak(self) -> float:
        return float(self.peak_per_drone.max(initial=0.0))

    @property
    def offenders(self) -> list[int]:
        """Drones over ``allowed``."""
        return [int(i) for i in np.flatnonzero(self.peak_per_drone > self.allowed)]

    @property
    def ok(self) -> bool:
        return self.peak <= self.allowed


@dataclass(frozen=True)
class Envelope:
    """The limit checks of one recording, in the order speeds, then accelerations."""

    horizontal: LimitCheck
    climb: LimitCheck
    descent: LimitCheck
    sustained_accel: LimitCheck
    peak_accel: LimitCheck

    @property
    def checks(self) -> tuple[LimitCheck, ...]:
        return (self.horizontal, self.climb, self.descent, self.sustained_accel,
                self.peak_accel)

    @property
    def speed_ok(self) -> bool:
        return self.horizontal.ok and self.climb.ok and self.descent.ok

    @property
    def accel_ok(self) -> bool:
        return self.sustained_accel.ok and self.peak_accel.ok


def window_samples(t: np.ndarray, window_s: float = ACCEL_WINDOW_S) -> int:
    """Samples spanned by a window of about ``window_s`` at the recording's median interval
    (at least 1, at most the recording's intervals; 0 for a single sample)."""
    if t.size < 2:
        return 0
    return int(min(t.size - 1, max(1, round(window_s / float(np.median(np.diff(t)))))))


def _max_mean_accel(t: np.ndarray, vel: np.ndarray, seen: np.ndarray | None,
                    w: int) -> np.ndarray:
    """(N,) largest ``|v[k+w] - v[k]| / (t[k+w] - t[k])`` (m/s^2, float32 arithmetic) over
    windows with no grounded sample, for velocities ``vel`` (T', N, 3) at times ``t`` (T',);
    ``seen`` (T'+1, N) counts the grounded samples before each sample (a cumulative sum;
    None: no sample is grounded)."""
    n = vel.shape[1]
    if vel.shape[0] <= w:
        return np.zeros(n)
    dv = vel[w:] - vel[:-w]
    acc = np.sqrt(dv[..., 0] ** 2 + dv[..., 1] ** 2 + dv[..., 2] ** 2)
    acc *= (1.0 / (t[w:] - t[:-w])).astype(np.float32)[:, None]
    if seen is not None:
        acc = np.where(seen[w + 1:] == seen[:-(w + 1)], acc, np.float32(0))
    return acc.max(axis=0, initial=0.0).astype(np.float64)


class EnvelopeScan:
    """The per-drone peaks of the five bounded quantities (horizontal, climb and descent
    speed, sustained and peak acceleration), gathered chunk by chunk: feed it every
    :class:`~planner.chunks.FlightChunk` of a recording walked with an overlap of at least
    :attr:`overlap` (a sample seen twice does no harm: peaks are maxima), then read
    :meth:`envelope`."""

    def __init__(self, recording: Recording) -> None:
        self.window = window_samples(recording.t)
        #: Samples consecutive chunks must share, so that every window lies in one.
        self.overlap = max(self.window, 1)
        self.allowances = allowances_for(recording)
        self.peaks = np.zeros((5, recording.n_drones))

    def add(self, chunk: FlightChunk) -> None:
        """Raise the peaks by one chunk's samples."""
        vel, peaks, w = chunk.vel, self.peaks, self.window
        np.maximum(peaks[0], np.hypot(vel[..., 0], vel[..., 1]).max(axis=0), out=peaks[0])
        np.maximum(peaks[1], vel[..., 2].max(axis=0), out=peaks[1])
        np.maximum(peaks[2], -vel[..., 2].min(axis=0), out=peaks[2])
        if w:
            grounded, seen = chunk.grounded, None
            if grounded.any():  # mid-show chunks, all airborne, need no count
                seen = np.zeros((grounded.shape[0] + 1, grounded.shape[1]), dtype=np.int32)
                np.cumsum(grounded, axis=0, out=seen[1:])
            np.maximum(peaks[3], _max_mean_accel(chunk.t, vel, seen, w), out=peaks[3])
            np.maximum(peaks[4], _max_mean_accel(chunk.t, vel, seen, 1), out=peaks[4])

    def envelope(self, limits: DroneLimits) -> Envelope:
        """The checks of the peaks gathered so far against ``limits``."""
        a, allow, peaks = limits.max_accel_mps2, self.allowances, self.peaks

        def check(row: int, key: str, name: str, unit: str, limit: float,
                  allowance: float) -> LimitCheck:
            return LimitCheck(key, name, unit, limit, limit * allowance, peaks[row])

        return Envelope(
            check(0, "max_speed_horizontal_mps", "horizontal speed", "m/s",
                  limits.max_speed_horizontal_mps, allow.speed),
            check(1, "max_speed_up_mps", "climb speed", "m/s", limits.max_speed_up_mps,
                  allow.speed),
            check(2, "max_speed_down_mps", "descent speed", "m/s", limits.max_speed_down_mps,
                  allow.speed),
            check(3, "max_accel_mps2", f"acceleration (mean over {ACCEL_WINDOW_S:g} s)",
                  "m/s^2", a, allow.sustained_accel),
            check(4, "max_accel_mps2", "acceleration (over one sample interval)", "m/s^2", a,
                  allow.peak_accel),
        )


def envelope(recording: Recording, limits: DroneLimits) -> Envelope:
    """The speed and acceleration checks of a recording, with the allowances of what made it
    (see the module docstring), in a pass of their own (:func:`planner.metrics.flight_metrics`
    makes them in its pass). Samples of a crashed drone are left out (a falling wreck is
    not flying)."""
    scan = EnvelopeScan(recording)
    for chunk in flight_chunks(recording, scan.overlap):
        scan.add(chunk)
    return scan.envelope(limits)
