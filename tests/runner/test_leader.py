"""The scripted leader: its reference on hand cases, the host flying it along its path, and a
script that may read it but never command it (refused by the host, and by connect())."""

from __future__ import annotations

import numpy as np
import pytest

from client_api.errors import DroneIdError
from client_api.protocol import (
    ErrorCode,
    Hello,
    OnboardRequest,
    Reply,
    SenseRequest,
    SetVelocityRequest,
    SleepRequest,
    SubmitRequest,
    Takeoff,
    TelemetryRequest,
)
from client_api.show import Show, use_show
from planner.recording import DroneState
from server.runner.host import ShowHost
from server.runner.leader import LeaderPath
from server.sim.config import EngineConfig
from tests.runner.test_pipe import ThreadHost

HOME = np.array([0.0, 0.0, 0.0])
#: From (0, 0, 4) east 10 m, then north 10 m, at 2 m/s from 3 s: arrives at 13 s, lands at 15 s.
PATH = LeaderPath(drone=1, path_m=[(10.0, 0.0, 4.0), (10.0, 10.0, 4.0)], speed_mps=2.0,
                  depart_s=3.0, hold_s=2.0, slots_m=[(-2.0, 0.0, 0.0), (-2.0, 2.0, 0.0)])


def test_the_reference_waits_moves_at_speed_along_each_leg_and_holds_the_end():
    t = np.array([0.0, 3.0, 5.5, 8.0, 10.5, 13.0, 20.0])
    pos, vel = PATH.reference(HOME, t)
    np.testing.assert_allclose(pos, [[0, 0, 4], [0, 0, 4], [5, 0, 4], [10, 0, 4], [10, 5, 4],
                                     [10, 10, 4], [10, 10, 4]], atol=1e-12)
    np.testing.assert_allclose(vel[[2, 4]], [[2, 0, 0], [0, 2, 0]])
    np.testing.assert_allclose(vel[[0, 1, 5, 6]], 0.0)
    assert PATH.arrive_s(HOME) == 13.0 and PATH.end_s(HOME) == 15.0
    np.testing.assert_array_equal(PATH.followers(3), [0, 2])


def test_a_leader_path_must_take_off_upwards():
    with pytest.raises(ValueError, match="take-off altitude"):
        LeaderPath(path_m=[(5.0, 0.0, 0.0)], speed_mps=1.0, slots_m=[(1.0, 0.0, 0.0)])


def _host(fidelity: str = "kinematic") -> tuple[ShowHost, np.ndarray]:
    config = EngineConfig(n_drones=3, seed=1, fidelity=fidelity, time_limit_s=40.0)
    return ShowHost(config, PATH), config.home_positions()[PATH.drone]


def _serve(host: ShowHost, request) -> Reply:
    return Reply.model_validate_json(host.handle(request.model_dump_json().encode()))


@pytest.mark.parametrize("fidelity", ["kinematic", "dynamic"])
def test_the_host_flies_the_leader_along_its_path_and_lands_it(fidelity):
    host, home = _host(fidelity)
    assert _serve(host, SleepRequest(seconds=PATH.end_s(home) + 4.0)).error is None
    rec = host.finish()
    flying = (rec.t >= PATH.depart_s) & (rec.t <= PATH.end_s(home))
    ref, _ = PATH.reference(home, rec.t[flying])
    lag = np.linalg.norm(rec.pos[flying, PATH.drone] - ref, axis=1)
    # it lags at the start and cuts the corner (4 m/s² to turn 2 m/s by 90°), else keeps up
    assert lag.max() < 1.5 and np.median(lag) < 0.3, (lag.max(), np.median(lag))
    assert rec.state[-1, PATH.drone] == DroneState.LANDED
    np.testing.assert_allclose(rec.pos[-1, PATH.drone, :2], [10.0, 10.0], atol=0.3)
    others = [d for d in range(3) if d != PATH.drone]
    assert np.all(rec.pos[:, others, 2] == 0.0)  # nobody commanded the others


def test_a_script_that_ends_early_leaves_no_leader_in_the_air():
    host, _ = _host()
    _serve(host, SleepRequest(seconds=5.0))
    rec = host.finish()
    assert rec.state[-1, PATH.drone] == DroneState.LANDED


@pytest.mark.parametrize("request_", [
    SubmitRequest(command=Takeoff(drone=1, altitude_m=2.0)),
    SetVelocityRequest(drone=1, velocity_mps=(1.0, 0.0, 0.0)),
    OnboardRequest(drone=1, period_s=0.1),
], ids=["submit", "set_velocity", "run_onboard"])
def test_the_host_refuses_to_let_a_script_command_the_leader(request_):
    host, _ = _host()
    reply = _serve(host, request_)
    assert reply.error.code == ErrorCode.BAD_DRONE_ID
    assert "drone 1 is the assignment's leader" in reply.error.message
    assert "sense()" in reply.error.message


def test_a_script_may_read_the_leader_and_command_the_others():
    host, _ = _host()
    assert _serve(host, TelemetryRequest(drone=1)).error is None
    assert _serve(host, SenseRequest(drone=0)).error is None
    assert _serve(host, SubmitRequest(command=Takeoff(drone=0, altitude_m=2.0))).error is None
    info = _serve(host, Hello()).show
    assert set(info.scripted_drones) == {1}


def test_connect_refuses_the_leader_with_the_hosts_reason_and_on_board_code_never_sees_it():
    served = ThreadHost(EngineConfig(n_drones=3, seed=1, fidelity="kinematic"), PATH)
    show = Show(served.transport())
    use_show(show)
    try:
        with pytest.raises(DroneIdError, match="drone 1 is the assignment's leader"):
            show.connect(1)
        follower = show.connect(0)
        follower.takeoff(4.0)
        ticked: set[int] = set()
        seen: list[bool] = []

        def law(state):
            ticked.add(state.drone)
            seen.append(any(n.id == 1 for n in state.reading.neighbours))
            return (0.0, 0.0, 0.0)

        follower.run_onboard(law, 0.1)
        show.sleep(6.0)
        follower.stop_onboard()
        follower.land()
    finally:
        use_show(None)
    rec = served.host.finish()
    assert ticked == {0} and any(seen)  # only the script's drone ticks; it senses the leader
    assert rec.pos[:, 1, 0].max() > 5.0  # the leader flew meanwhile
