"""Turn a Plan into a runnable client_api script (``showlab run show.py --drones N`` flies it).

The script connects to every drone, sets the LED keyframes (one that falls inside a moving
segment is set when that segment starts) and flies each segment of the plan as one
``with parallel():`` block of ``goto`` calls; before each segment it waits until the segment's
planned start (``until(t)``, show time measured from the script's start), so the flight keeps
the plan's schedule and ends when the plan does.

The simulator times a ``goto`` with a trapezoidal profile (:mod:`planner.profiles`, path
acceleration ``max_accel_mps2``); the script picks each speed when the segment starts, from
the time left until its planned end (the formula of :func:`speed_for_duration`, capped at the
limit along the move), so a segment that starts late (the radio's delay) still ends on
schedule and lateness never adds up. The shape of the speed profile differs from the plan's
smooth scaling; the waypoints, their times and the straight paths between them do not.
Takeoff and landing run at the simulator's vertical speed limits, quicker than the plan's
smooth climb and descent: the script starts them late by the difference, so the drones reach
the climb altitude, and the ground, at the planned times.

The plan must begin landed and end landed (see :func:`planner.trajectories.show.flight_plan`,
which adds the takeoff from the simulator's home grid and the landing to any plan): the first
segment becomes ``takeoff``, the last ``land``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from planner.atomic import write_atomic
from planner.ground import HOME_SPACING_M
from planner.leds import EFFECTS, SOLID
from planner.profiles import max_speed_along, segment_duration
from planner.trajectories.plan import GROUND_Z_M, Plan
from planner.trajectories.show import CLIMB_ALTITUDE_M, flight_plan

#: Waypoint moves shorter than this (m) are not flown (the drone holds).
MIN_MOVE_M = 1e-6


def speed_for_duration(length_m: np.ndarray, duration_s: float, accel_mps2: float) -> np.ndarray:
    """Cruise speed (m/s) making a rest-to-rest trapezoidal move of ``length_m`` last
    ``duration_s`` at ``accel_mps2``: ``v = (aT - sqrt(a^2 T^2 - 4 a L)) / 2``.

    Raises ValueError when ``duration_s`` is too short even at full acceleration
    (``a T^2 < 4 L``).
    """
    length = np.asarray(length_m, dtype=np.float64)
    a, t = accel_mps2, duration_s
    disc = a * a * t * t - 4.0 * a * length
    if np.any(disc < -1e-9 * a * a * t * t):
        raise ValueError(f"a {length.max():.2f} m move cannot be flown in {t:.3f} s at "
                         f"{a:.2f} m/s^2")
    return 0.5 * (a * t - np.sqrt(np.maximum(disc, 0.0)))


def is_landed_flight(plan: Plan) -> bool:
    """True when every drone begins and ends on the ground, with something in between."""
    z = plan.positions[:, :, 2]
    return bool(plan.n_waypoints >= 3 and np.all(z[:, 0] <= GROUND_Z_M)
                and np.all(z[:, -1] <= GROUND_Z_M))


def _check_flyable(plan: Plan) -> None:
    if not is_landed_flight(plan):
        raise ValueError("a script needs a plan that takes off from the ground and lands again; "
                         "wrap it with planner.trajectories.show.flight_plan(plan)")
    for k, name in ((0, "first"), (plan.n_waypoints - 2, "last")):
        xy_move = np.abs(plan.positions[:, k + 1, :2] - plan.positions[:, k, :2]).max()
        if xy_move > 1e-6:
            raise ValueError(f"the {name} segment of the plan must be vertical (takeoff/landing), "
                             f"but a drone moves {xy_move:.3f} m sideways")


def _led_lines(plan: Plan, lo_s: float, hi_s: float, indent: str) -> list[str]:
    """set_led calls for keyframes in ``[lo_s, hi_s)``, the last one per drone winning."""
    lines = []
    codes = plan.effect_codes()
    for key in np.flatnonzero((plan.led_times >= lo_s) & (plan.led_times < hi_s)):
        for i, ((r, g, b), code) in enumerate(zip(plan.led_colors[key].tolist(),
                                                  codes[key].tolist(), strict=True)):
            extra = "" if code == SOLID else f", effect={EFFECTS[code]!r}"
            lines.append(f"{indent}drones[{i}].set_led({r}, {g}, {b}{extra})")
    return lines


def _vertical_s(plan: Plan, k: int, speed_mps: float) -> float:
    """Seconds the simulator takes for the vertical segment ``k`` (its takeoff or land runs at
    ``speed_mps`` with the trapezoidal profile), the slowest drone's."""
    height = np.abs(plan.positions[:, k + 1, 2] - plan.positions[:, k, 2])
    return float(segment_duration(height, speed_mps, plan.limits.max_accel_mps2).max())


def script_text(plan: Plan, file_name: str = "show.py") -> str:
    """The source of a client_api script flying ``plan`` (see the module docstring)."""
    _check_flyable(plan)
    n, accel, limits = plan.n_drones, plan.limits.max_accel_mps2, plan.limits
    times, pos = plan.times, plan.positions
    last = plan.n_waypoints - 2
    out = [
        f'"""Generated by Showlab from a {plan.method or "planned"} plan: {n} drones, '
        f'{plan.duration_s:.1f} s planned.',
        "",
        f"Fly it: showlab run {file_name} --drones {n}",
        '"""',
        "",
        "import math",
        "",
        "from client_api import connect, current_show, parallel, sleep",
        "",
        f"ACCEL = {accel!r}  # m/s^2: the path acceleration the simulator flies a goto with",
        f"drones = [connect(i) for i in range({n})]",
        "show = current_show()",
        "t0 = show.time_s",
        "",
        "",
        "def left(t_s):",
        '    """Seconds from now until t_s seconds into the plan."""',
        "    return t0 + t_s - show.time_s",
        "",
        "",
        "def until(t_s):",
        '    """Wait until t_s seconds into the plan, so every segment starts on schedule."""',
        "    if left(t_s) > 0:",
        "        sleep(left(t_s))",
        "",
        "",
        "def speed(length_m, seconds, cap_mps):",
        '    """Cruise speed (m/s) making a rest-to-rest goto of length_m last seconds, at most',
        "    cap_mps (the limit along its direction): a segment that starts late (the radio's",
        '    delay) is flown a little faster and still ends on schedule."""',
        "    disc = ACCEL * ACCEL * seconds * seconds - 4.0 * ACCEL * length_m",
        "    if seconds <= 0 or disc <= 0:",
        "        return cap_mps",
        "    return min(0.5 * (ACCEL * seconds - math.sqrt(disc)), cap_mps)",
        "",
        "",
    ]
    leds = _led_lines(plan, -np.inf, times[1], "    ")
    if leds:
        out += ["with parallel():", *leds]
    climb_s = _vertical_s(plan, 0, limits.max_speed_up_mps)
    out += [f"# takeoff: {times[0]:.2f} s -> {times[1]:.2f} s (the climb takes {climb_s:.2f} s)",
            f"until({times[1] - climb_s:.4f})", "with parallel():"]
    out += [f"    drones[{i}].takeoff({pos[i, 1, 2]:.3f})" for i in range(n)]
    for k in range(1, last):
        lo, hi = times[k], times[k + 1]
        delta = pos[:, k + 1] - pos[:, k]
        length = np.linalg.norm(delta, axis=1)
        moving = np.flatnonzero(length > MIN_MOVE_M)
        out += [f"# segment {k}: {lo:.2f} s -> {hi:.2f} s", f"until({lo:.4f})"]
        body = _led_lines(plan, lo, hi, "    ")
        if moving.size == 0:
            out += ["with parallel():", *body] if body else []
            continue
        speed = speed_for_duration(length[moving], hi - lo, accel)
        cap = max_speed_along(delta[moving] / length[moving, None], limits)
        if np.any(speed > cap * (1.0 + 1e-6)):
            raise ValueError(f"segment {k} cannot be flown in {hi - lo:.3f} s within the "
                             "drone speed limits")
        out += [f"seconds = left({hi:.4f})", "with parallel():", *body]
        for i, length_m, v_max in zip(moving.tolist(), length[moving].tolist(), cap.tolist(),
                                      strict=True):
            x, y, z = pos[i, k + 1].tolist()
            out.append(f"    drones[{i}].goto({x:.4f}, {y:.4f}, {z:.4f}, "
                       f"speed=speed({length_m:.4f}, seconds, {v_max:.4f}))")
    descent_s = _vertical_s(plan, last, limits.max_speed_down_mps)
    body = _led_lines(plan, times[last], np.inf, "    ")
    out += [f"# landing: {times[last]:.2f} s -> {times[-1]:.2f} s (the descent takes "
            f"{descent_s:.2f} s)", f"until({max(times[last], times[-1] - descent_s):.4f})",
            "with parallel():", *body]
    out += [f"    drones[{i}].land()" for i in range(n)]
    return "\n".join(out) + "\n"


def flyable(plan: Plan, *, grid_spacing_m: float = HOME_SPACING_M,
            climb_altitude_m: float = CLIMB_ALTITUDE_M) -> Plan:
    """``plan`` itself when it begins and ends landed, else it wrapped by
    :func:`~planner.trajectories.show.flight_plan` (takeoff from the simulator's home grid of
    ``grid_spacing_m``, climb to ``climb_altitude_m``, an ``auto`` move to the plan's start,
    the plan, an ``auto`` move back over the grid, landing)."""
    if is_landed_flight(plan):
        return plan
    return flight_plan(plan, grid_spacing_m=grid_spacing_m, climb_altitude_m=climb_altitude_m)


def write_script(plan: Plan, path: str | Path, **flight: float) -> Path:
    """Write the script flying ``flyable(plan, **flight)`` to ``path`` (atomically)."""
    path = Path(path)
    text = script_text(flyable(plan, **flight), path.name)
    return write_atomic(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))
