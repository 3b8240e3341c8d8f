"""How well the followers kept their slots behind a scripted leader, measured on the recording.

A follower's *slot* at a sample is the leader's recorded position plus the follower's offset
(``LeaderPath.slots_m``); its *error* is its recorded distance from the slot, m. Nothing the
script reports is used. Over the leader's flight, from ``depart_s`` to ``end_s`` (the end of
its hold at the last waypoint), the grader takes the mean and the max of the error over every
follower and sample; the show is *completed* at the first sample of the hold
(``arrive_s`` to ``end_s``) where every follower is within ``tolerance_m`` of its slot and
none has crashed. Samples the recording does not have (it ended early) count as missed: a
flight window without samples has no error (null) and is not completed.

Cost O(T x N), vectorized over samples and drones.
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, Field

from planner.recording import DroneState, Recording
from server.runner.leader import LeaderPath

_EPS_S = 1e-9


class FollowResult(BaseModel):
    """The formation behind the leader, as the grader measured it. Metres and seconds."""

    mean_error_m: float | None = Field(
        description="mean distance of the followers from their slots over the leader's flight")
    max_error_m: float | None = Field(description="the largest such distance")
    completed: bool = Field(description="every follower held its final slot during the hold")
    settle_s: float | None = Field(
        description="when that first happened, seconds after the leader reached the last "
                    "waypoint (null: never)")
    final_error_m: float | None = Field(
        description="at the last sample of the hold, the worst follower's distance from its "
                    "slot (null: the recording ended before the hold)")


def slot_errors(recording: Recording, leader: LeaderPath) -> np.ndarray:
    """(T, N - 1) m: each follower's distance from its slot at each sample."""
    pos = recording.pos.astype(np.float64)
    slots = pos[:, leader.drone, None, :] + np.asarray(leader.slots_m, dtype=np.float64)
    return np.linalg.norm(pos[:, leader.followers(recording.n_drones)] - slots, axis=2)


def check_following(recording: Recording, leader: LeaderPath, home_m: np.ndarray,
                    tolerance_m: float) -> FollowResult:
    """See the module docstring; ``home_m`` (3,) is the leader's home position."""
    t = recording.t
    arrive, end = leader.arrive_s(home_m), leader.end_s(home_m)
    err = slot_errors(recording, leader)
    flight = (t >= leader.depart_s - _EPS_S) & (t <= end + _EPS_S)
    hold = (t >= arrive - _EPS_S) & flight
    crashed = (recording.state[:, leader.followers(recording.n_drones)]
               == DroneState.CRASHED).any(axis=1)
    held = hold & (err <= tolerance_m).all(axis=1) & ~crashed
    first = int(np.argmax(held)) if held.any() else None
    return FollowResult(
        mean_error_m=float(err[flight].mean()) if flight.any() else None,
        max_error_m=float(err[flight].max()) if flight.any() else None,
        completed=first is not None,
        settle_s=None if first is None else float(t[first] - arrive),
        final_error_m=float(err[hold][-1].max()) if hold.any() else None)
