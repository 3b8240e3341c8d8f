"""A scripted leader: a drone the assignment flies along a path, which the student cannot command.

:class:`LeaderPath` is the path as an assignment writes it (``leader:`` in the YAML,
docs/assignments.md): the drone, its waypoints, its cruise speed, when it sets off, how long it
holds at the end, and the followers' slots relative to it. Its *reference* is a point moving at
``speed_mps`` along the polyline from the take-off point (the drone's home, at the first
waypoint's height) through every waypoint: it waits there until ``depart_s``, reaches the last
waypoint at :attr:`LeaderPath.arrive_s` and stays there until :attr:`LeaderPath.end_s`
(``arrive_s + hold_s``). Show time in seconds, positions in metres (x east, y north, z up).

:class:`LeaderPilot` flies it on the trusted side of the grader's pipe: at 0 s it submits the
leader's take-off, and an on-board controller of the host's own (not the script's) steers the
leader with velocity setpoints ``v = v_ref(t) + k_p (r(t) - x)`` (on board: no link delay, no
loss; the vehicle's limits hold, so it lags the reference as it sets off and cuts its corners
by about a metre at 2.5 m/s); at ``end_s`` it submits the leader's landing. It wraps the
transport's on-board handler: the leader's states are answered here, every other drone's go to
the script as before, so the script never sees the leader's ticks.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cached_property

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from client_api.errors import DroneIdError
from client_api.protocol import (
    Land,
    OnboardRequest,
    OnboardTick,
    SetVelocityRequest,
    SubmitRequest,
    Takeoff,
)

#: Requests that command a drone (a script's, refused for the leader); reads are allowed.
COMMANDING = (SubmitRequest, SetVelocityRequest, OnboardRequest)


class LeaderPath(BaseModel):
    """The leader's flight and the formation behind it (see the module docstring)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    drone: int = Field(0, ge=0, description="the leader's drone id")
    path_m: tuple[tuple[float, float, float], ...] = Field(
        min_length=1, description="waypoints (x, y, z) m flown in order after the take-off")
    speed_mps: float = Field(gt=0, description="cruise speed along the path, m/s")
    depart_s: float = Field(8.0, ge=0, description="show time the leader sets off, s")
    hold_s: float = Field(5.0, ge=0, description="time it holds the last waypoint, s")
    slots_m: tuple[tuple[float, float, float], ...] = Field(
        min_length=1, description="each follower's slot relative to the leader (dx, dy, dz) m, "
        "followers in id order (every drone but the leader)")
    clearance_m: float = Field(
        1.0, ge=0, description="the least clearance (surface distance minus the drone radius) "
        "the path keeps from every obstacle, m: checked when the assignment loads")
    gain_per_s: float = Field(1.0, gt=0, description="k_p of the path-following law, 1/s")
    period_s: float = Field(0.1, gt=0, description="the leader's controller period, s")

    @model_validator(mode="after")
    def _flies_up(self) -> LeaderPath:
        if self.path_m[0][2] <= 0:
            raise ValueError("the first waypoint's height (z) is the take-off altitude: it "
                             f"must be above the ground (> 0 m), got {self.path_m[0][2]:g}")
        return self

    def followers(self, n_drones: int) -> np.ndarray:
        """(n_drones - 1,) the follower ids in slot order."""
        return np.delete(np.arange(n_drones), self.drone)

    def waypoints(self, home_m: np.ndarray) -> np.ndarray:
        """(W + 1, 3) m: the take-off point above ``home_m`` (3,), then the path."""
        take_off = np.array([home_m[0], home_m[1], self.path_m[0][2]], dtype=np.float64)
        return np.vstack([take_off, np.asarray(self.path_m, dtype=np.float64)])

    @cached_property
    def _lengths(self) -> np.ndarray:
        pts = np.asarray(self.path_m, dtype=np.float64)
        return np.linalg.norm(np.diff(pts, axis=0), axis=1)

    def arrive_s(self, home_m: np.ndarray) -> float:
        """When the reference reaches the last waypoint, s."""
        first = float(np.linalg.norm(self.waypoints(home_m)[1] - self.waypoints(home_m)[0]))
        return self.depart_s + (first + float(self._lengths.sum())) / self.speed_mps

    def end_s(self, home_m: np.ndarray) -> float:
        """When the hold at the last waypoint ends and the leader lands, s."""
        return self.arrive_s(home_m) + self.hold_s

    def reference(self, home_m: np.ndarray, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(position (T, 3) m, velocity (T, 3) m/s)`` of the reference at times ``t_s`` (T,)."""
        pts = self.waypoints(home_m)
        legs = np.diff(pts, axis=0)
        lengths = np.linalg.norm(legs, axis=1)
        cum = np.concatenate([[0.0], np.cumsum(lengths)])
        t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
        s = np.clip((t - self.depart_s) * self.speed_mps, 0.0, cum[-1])
        pos = np.column_stack([np.interp(s, cum, pts[:, k]) for k in range(3)])
        moving = (t > self.depart_s) & (s < cum[-1])
        leg = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(legs) - 1)
        unit = legs / np.maximum(lengths, 1e-12)[:, None]
        vel = np.where(moving[:, None], unit[leg] * self.speed_mps, 0.0)
        return pos, vel


class LeaderPilot:
    """Flies a :class:`LeaderPath` on an engine (see the module docstring)."""

    def __init__(self, path: LeaderPath, engine) -> None:
        self.path = path
        self.engine = engine
        self._home = engine.home_positions[path.drone].copy()
        self._end_s = path.end_s(self._home)
        self.landing = False

    def start(self) -> None:
        """Submit the take-off and register the leader's controller (at 0 s)."""
        self.engine.submit(Takeoff(drone=self.path.drone, altitude_m=self.path.path_m[0][2]))
        self.engine.register_onboard(self.path.drone, self.path.period_s)

    def land(self) -> None:
        """Stop steering and submit the leader's landing (once)."""
        if not self.landing:
            self.landing = True
            self.engine.register_onboard(self.path.drone, None)
            self.engine.submit(Land(drone=self.path.drone))

    def refuse(self, request) -> None:
        """DroneIdError if ``request`` would command the leader."""
        if isinstance(request, COMMANDING):
            drone = request.command.drone if isinstance(request, SubmitRequest) else request.drone
            if drone == self.path.drone:
                raise DroneIdError(self.refusal())

    def refusal(self) -> str:
        """Why a script may not command the leader (what the student reads)."""
        return (f"drone {self.path.drone} is the assignment's leader: the grader flies its "
                "path, and your script cannot command it; fly the followers and read the "
                "leader with sense()")

    def wrap(self, inner: Callable[[OnboardTick], list]) -> Callable[[OnboardTick], list]:
        """An on-board handler answering the leader's state here and the others by ``inner``."""

        def handler(tick: OnboardTick) -> list:
            mine = [k for k, s in enumerate(tick.states) if s.drone == self.path.drone]
            if not mine:
                return inner(tick)
            answers: list = [None] * len(tick.states)
            (k,) = mine
            answers[k] = self._steer(tick.states[k])
            rest = [s for s in tick.states if s.drone != self.path.drone]
            if rest:
                others = iter(inner(OnboardTick(t_s=tick.t_s, states=rest)))
                answers = [a if j == k else next(others) for j, a in enumerate(answers)]
            return answers

        return handler

    def _steer(self, state) -> tuple[float, float, float] | None:
        if state.t_s >= self._end_s - 1e-9:
            self.land()
            return None
        pos, vel = self.path.reference(self._home, np.array([state.t_s]))
        v = vel[0] + self.path.gain_per_s * (pos[0] - np.asarray(state.position_m))
        return tuple(float(c) for c in v)
