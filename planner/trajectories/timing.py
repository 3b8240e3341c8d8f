"""Rest-to-rest time scalings of a straight segment, and the shortest duration within limits.

A segment of a :class:`~planner.trajectories.plan.Plan` moves every drone from ``p0`` to ``p1``
as ``p(t) = p0 + s(t / T) (p1 - p0)`` with one normalised scaling ``s`` shared by every drone:

* ``min_jerk`` — the 5th-order polynomial ``10u^3 - 15u^4 + 6u^5`` (zero speed and
  acceleration at both ends);
* ``septic`` — the 7th-order polynomial ``35u^4 - 84u^5 + 70u^6 - 20u^7`` (zero speed,
  acceleration and jerk at both ends).

Because the scaling is shared, the relative position of two drones moves on a straight line
during a segment, so their closest approach equals that of plain linear motion between the
waypoints (the property CAPT's guarantee rests on).

Units: metres, seconds, m/s, m/s^2.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from planner.limits import DroneLimits

Scaling = Literal["min_jerk", "septic"]
SCALINGS: tuple[str, ...] = ("min_jerk", "septic")

#: Peak of ds/du and of |d2s/du2| over u in [0, 1], per scaling.
_PEAK_SPEED = {"min_jerk": 15.0 / 8.0, "septic": 35.0 / 16.0}
_PEAK_ACCEL = {"min_jerk": 10.0 / np.sqrt(3.0), "septic": 84.0 * np.sqrt(5.0) / 25.0}
#: Relative slack forgiven when checking a plan against the limits (rounding only).
LIMIT_RTOL = 1e-6


def check_scaling(name: str) -> None:
    """Raise ValueError if ``name`` is not a known scaling."""
    if name not in SCALINGS:
        raise ValueError(f"unknown time scaling {name!r}; choose one of {', '.join(SCALINGS)}")


def scale(name: str, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(s, ds/du, d2s/du2)`` of scaling ``name`` at normalised times ``u`` (clipped to [0,1])."""
    u = np.clip(np.asarray(u, dtype=np.float64), 0.0, 1.0)
    if name == "min_jerk":
        s = u**3 * (10.0 + u * (-15.0 + 6.0 * u))
        ds = 30.0 * u**2 * (1.0 - u) ** 2
        dds = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u)
    elif name == "septic":
        s = u**4 * (35.0 + u * (-84.0 + u * (70.0 - 20.0 * u)))
        ds = 140.0 * u**3 * (1.0 - u) ** 3
        dds = 420.0 * u**2 * (1.0 - u) ** 2 * (1.0 - 2.0 * u)
    else:
        check_scaling(name)
        raise AssertionError("unreachable")
    return s, ds, dds


def peak_rates(delta_m: np.ndarray, duration_s: np.ndarray | float, name: str
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Peak horizontal speed, signed peak vertical speed and peak acceleration of each move.

    ``delta_m`` (..., 3) is ``p1 - p0``; returns arrays of shape ``delta_m.shape[:-1]``.
    The vertical speed is positive for a climb, negative for a descent.
    """
    check_scaling(name)
    delta = np.asarray(delta_m, dtype=np.float64)
    duration = np.asarray(duration_s, dtype=np.float64)
    cv, ca = _PEAK_SPEED[name], _PEAK_ACCEL[name]
    with np.errstate(divide="ignore", invalid="ignore"):
        horizontal = cv * np.hypot(delta[..., 0], delta[..., 1]) / duration
        vertical = cv * delta[..., 2] / duration
        accel = ca * np.linalg.norm(delta, axis=-1) / duration**2
    return horizontal, vertical, accel


def min_duration(delta_m: np.ndarray, limits: DroneLimits, name: str = "min_jerk") -> np.ndarray:
    """Shortest duration (s) of each move ``delta_m`` (..., 3) that keeps it within ``limits``.

    A zero move gets 0 s. Take the max over drones to time a shared segment.
    """
    check_scaling(name)
    delta = np.asarray(delta_m, dtype=np.float64)
    cv, ca = _PEAK_SPEED[name], _PEAK_ACCEL[name]
    dz = delta[..., 2]
    by_h = cv * np.hypot(delta[..., 0], delta[..., 1]) / limits.max_speed_horizontal_mps
    by_up = cv * np.maximum(dz, 0.0) / limits.max_speed_up_mps
    by_down = cv * np.maximum(-dz, 0.0) / limits.max_speed_down_mps
    by_a = np.sqrt(ca * np.linalg.norm(delta, axis=-1) / limits.max_accel_mps2)
    return np.maximum.reduce([by_h, by_up, by_down, by_a])


def limit_violations(delta_m: np.ndarray, duration_s: np.ndarray, limits: DroneLimits,
                     name: str, segment_ids: np.ndarray | None = None) -> list[str]:
    """Describe every move of ``delta_m`` (N, S, 3) over ``duration_s`` (S,) that is too fast.

    Returns one message per offending (drone, segment) pair, e.g.
    ``"drone 3, segment 1: horizontal speed 9.20 m/s > 8.00 m/s"``, numbering segments by
    ``segment_ids`` (S,) (default 0..S-1); empty when all is well.
    """
    ids = np.arange(np.shape(duration_s)[0]) if segment_ids is None else segment_ids
    h, v, a = peak_rates(delta_m, np.asarray(duration_s)[None, :], name)
    tol = 1.0 + LIMIT_RTOL
    checks = (
        ("horizontal speed", h, limits.max_speed_horizontal_mps, "m/s"),
        ("climb speed", v, limits.max_speed_up_mps, "m/s"),
        ("descent speed", -v, limits.max_speed_down_mps, "m/s"),
        ("acceleration", a, limits.max_accel_mps2, "m/s^2"),
    )
    messages = []
    for what, value, cap, unit in checks:
        for i, k in zip(*np.nonzero(value > cap * tol), strict=True):
            messages.append(f"drone {i}, segment {ids[k]}: {what} {value[i, k]:.2f} {unit} "
                            f"> {cap:.2f} {unit}")
    return messages
