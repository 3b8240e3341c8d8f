"""The ``show.py`` that ``showlab plan`` writes flies the plan's flight: the same duration, the
drones at every waypoint when the plan has them there, and on the planned path in between.
So does the script of any airborne plan (wrapped in a flight by ``write_script``)."""

from __future__ import annotations

import numpy as np
import pytest

from planner.recording import Recording
from planner.trajectories import Plan, flight_plan, ground_grid, straight_synchronized, write_script
from server.cli import main

#: Per fidelity, how far a flown drone may be from the plan at a waypoint time, and off the
#: planned straight path at any time (m): tracking error only (kinematic: a few mm measured;
#: dynamic: 7 cm measured).
TOLERANCE_M = {"kinematic": 0.05, "dynamic": 0.15}
#: Flown and planned flights may end this far apart (s): the simulator's touchdown (0.1 s
#: measured).
DURATION_S = 0.2


def _fly(script, n: int, fidelity: str) -> Recording:
    from client_api import Show
    from server.runner.inprocess import fly_script

    flown = fly_script(script, Show.local(n_drones=n, fidelity=fidelity), spin_warning_s=None)
    assert flown.outcome.ok, flown.outcome.traceback_text
    return flown.recording


def _off_path_m(plan: Plan, t: np.ndarray, pos: np.ndarray) -> np.ndarray:
    """(T, N) distance of each flown position from the drone's planned segment at that time."""
    seg = np.clip(np.searchsorted(plan.times, t, side="right") - 1, 0, plan.n_waypoints - 2)
    a = plan.positions[:, seg].transpose(1, 0, 2)
    d = plan.positions[:, seg + 1].transpose(1, 0, 2) - a
    length2 = np.einsum("tni,tni->tn", d, d)
    u = np.divide(np.einsum("tni,tni->tn", pos - a, d), length2, out=np.zeros(length2.shape),
                  where=length2 > 0)
    return np.linalg.norm(pos - (a + np.clip(u, 0, 1)[..., None] * d), axis=2)


def _check_flown(plan: Plan, planned: Recording, flown: Recording, tolerance_m: float) -> None:
    assert not flown.crashed_ids()
    assert flown.duration_s == pytest.approx(planned.duration_s, abs=DURATION_S)
    waypoint_t = plan.times[1:-1]
    at = np.minimum(np.searchsorted(flown.t, waypoint_t - 1e-9), flown.n_samples - 1)
    want, _, _ = plan.state_at(waypoint_t)
    assert np.linalg.norm(flown.pos[at] - want, axis=2).max() < tolerance_m
    inside = flown.t <= plan.times[-1]
    assert _off_path_m(plan, flown.t[inside], flown.pos[inside]).max() < tolerance_m
    np.testing.assert_allclose(flown.pos[-1], planned.pos[-1], atol=0.1)


@pytest.fixture
def planned(tmp_path):
    for kind in ("grid", "ring"):
        assert main(["formation", kind, "--drones", "9", "--center", "0,0,12",
                     "--out", str(tmp_path / f"{kind}.json")]) == 0
    out = tmp_path / "p"
    assert main(["plan", str(tmp_path / "grid.json"), str(tmp_path / "ring.json"),
                 "--hold", "1", "--out", str(out)]) == 0
    return out


@pytest.mark.parametrize("fidelity", ["kinematic", "dynamic"])
def test_show_py_flies_the_plans_flight(planned, fidelity):
    plan = Plan.load(planned / "plan.json")
    _check_flown(plan, Recording.load(planned / "recording.npz"),
                 _fly(planned / "show.py", plan.n_drones, fidelity), TOLERANCE_M[fidelity])


def test_the_script_of_an_airborne_plan_flies_its_flight(tmp_path):
    starts = ground_grid(4) + [0, 0, 6]
    goals = np.array([[-3.0, 0, 8], [3, 0, 8], [0, -3, 8], [0, 3, 8]])
    plan = straight_synchronized(starts, goals)
    flight = flight_plan(plan)
    script = write_script(plan, tmp_path / "show.py")
    _check_flown(flight, flight.sample(25), _fly(script, 4, "kinematic"),
                 TOLERANCE_M["kinematic"])
