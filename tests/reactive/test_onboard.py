"""run_onboard: called at its period with the drone's own state and reading, its setpoint
applied with no link delay (even on a link that loses 30 % of its packets), on the embedded
simulator, over the pipe and in the sandbox; control_loop ticks in show time; refusals."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

from client_api.errors import InvalidValueError
from server.runner.outcome import Outcome
from server.runner.run import run_sandboxed
from server.runner.sandbox import Limits
from server.sim.config import EngineConfig, LinkConfig
from tests.reactive.conftest import airborne, make_show
from tests.runner.conftest import assert_same_flight, embedded_recording, needs_bwrap


def test_control_loop_ticks_every_period_in_show_time(transport_kind):
    show = make_show(transport_kind, n_drones=1, fidelity="kinematic", physics_rate_hz=100.0)
    t0 = show.time_s
    ticks = list(show.control_loop(0.25, duration_s=2.0))
    assert [t.index for t in ticks] == list(range(9))
    assert [t.t_s - t0 for t in ticks] == pytest.approx([0.25 * k for k in range(9)])
    late = []
    for tick in show.control_loop(0.1, duration_s=0.5):
        late.append(tick.t_s)
        if tick.index == 1:
            show.sleep(0.25)  # a slow body: the next ticks come at once, then on schedule
    base = late[0]
    assert np.round(np.subtract(late, base), 6).tolist() == [0.0, 0.1, 0.35, 0.35, 0.4, 0.5]


def test_control_loop_refuses_bad_periods():
    show = make_show("local", n_drones=1)
    for period, duration in [(0, None), (-1, None), (float("nan"), None), (0.1, -1.0)]:
        with pytest.raises(InvalidValueError, match="control_loop"):
            next(show.control_loop(period, duration))


def _log_onboard(show, drone, period_s):
    calls = []

    def law(state):
        calls.append((state.t_s, state.position_m, state.velocity_mps, len(state.reading
                                                                           .neighbours)))
        return (1.0, 0.0, 0.0)

    drone.run_onboard(law, period_s)
    return calls


@pytest.mark.parametrize("loss", [0.0, 0.3])
def test_onboard_code_runs_at_its_period_with_no_link_delay(transport_kind, loss):
    show = make_show(transport_kind, n_drones=3, fidelity="kinematic", physics_rate_hz=100.0,
                     link=LinkConfig(latency_s=0.5, loss_prob=loss))
    drones = airborne(show)
    registered_s = show.time_s
    calls = _log_onboard(show, drones[0], 0.1)
    show.sleep(1.0)
    times = [c[0] for c in calls]
    assert np.diff(times) == pytest.approx([0.1] * (len(times) - 1))
    assert times[0] == pytest.approx(registered_s + 0.1)  # one period after registering
    assert all(c[3] == 2 for c in calls)  # it sees its two neighbours
    # the first setpoint moves the drone in the very next step, not a link latency later
    assert calls[0][2][0] == 0.0 and calls[1][2][0] > 0.0
    drones[0].stop_onboard()
    n = len(calls)
    show.sleep(0.5)
    assert len(calls) == n
    show.finish()


def test_the_same_law_from_the_ground_waits_for_the_link():
    show = make_show("local", n_drones=1, fidelity="kinematic", physics_rate_hz=100.0,
                     link=LinkConfig(latency_s=0.5))
    (drone,) = airborne(show)
    drone.set_velocity(1.0, 0.0, 0.0)
    show.sleep(0.45)
    assert show.transport.engine.fleet.vel[0, 0] == 0.0  # still in the air


def test_onboard_setpoints_and_periods_are_checked(transport_kind):
    show = make_show(transport_kind, n_drones=1, fidelity="kinematic")
    drone = show.connect(0)
    drone.takeoff(1.0)
    with pytest.raises(InvalidValueError, match="function"):
        drone.run_onboard("not a function", 0.1)
    for period in (0, -0.1, float("inf"), "0.1"):
        with pytest.raises(InvalidValueError, match="period"):
            drone.run_onboard(lambda state: None, period)
    with pytest.raises(InvalidValueError, match="physics step"):
        drone.run_onboard(lambda state: None, 1e-4)
    drone.run_onboard(lambda state: (1.0, float("nan"), 0.0), 0.1)
    with pytest.raises(InvalidValueError, match="on-board controller"):
        show.sleep(0.5)


FOLLOW = textwrap.dedent("""
    from client_api import current_show
    show = current_show()
    drones = [show.connect(i) for i in range(2)]
    with show.parallel():
        for d in drones:
            d.takeoff(2.0)
    seen = []
    def law(state):
        seen.append(round(state.t_s, 6))
        (n,) = state.reading.neighbours
        return (0.5 * n.position_m[0], 0.0, 0.0)
    drones[1].run_onboard(law, 0.1)
    drones[0].set_velocity(1.0, 0.0, 0.0)
    show.sleep(2.0)
    drones[1].stop_onboard()
    print("ticks", len(seen), seen[1] - seen[0])
""")


@needs_bwrap
def test_onboard_code_runs_inside_the_sandbox_as_embedded(tmp_path):
    config = EngineConfig(n_drones=2, seed=4, fidelity="kinematic", physics_rate_hz=100.0)
    result = run_sandboxed(FOLLOW, config, Limits(wall_s=30.0), mode="bubblewrap")
    assert result.outcome is Outcome.OK, (result.message, result.stderr)
    assert result.stdout.split()[:2] == ["ticks", "20"]
    assert float(result.stdout.split()[2]) == pytest.approx(0.1)
    assert_same_flight(result.recording, embedded_recording(FOLLOW, config, tmp_path))


@needs_bwrap
def test_an_error_in_onboard_code_in_the_sandbox_is_the_students_traceback():
    script = textwrap.dedent("""
        from client_api import current_show
        show = current_show()
        drone = show.connect(0)
        drone.takeoff(2.0)
        def law(state):
            return 1.0 / 0.0
        drone.run_onboard(law, 0.1)
        show.sleep(5.0)
    """)
    config = EngineConfig(n_drones=1, fidelity="kinematic")
    result = run_sandboxed(script, config, Limits(wall_s=30.0), mode="bubblewrap")
    assert result.outcome is Outcome.ERROR, (result.message, result.stderr)
    assert "ZeroDivisionError" in result.message and "in law" in result.traceback_text
    assert result.recording.meta["duration_s"] < 5.0  # the wait ended at the tick
