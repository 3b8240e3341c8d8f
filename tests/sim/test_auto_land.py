"""The show's own landing after a script stopped early: ``Engine.land_everyone``/``finish``."""

from __future__ import annotations

import numpy as np
import pytest

from client_api.protocol import ErrorCode, Goto, Land, Phase, Takeoff
from planner.recording import DroneState, EventKind
from server.sim.config import EngineConfig
from server.sim.engine import Engine


def flying_show(fidelity: str, **settings) -> tuple[Engine, list]:
    """Four drones: 0 and 1 hover at 6 m with a long goto queued, 2 is landed, 3 landed after
    a flight; the script has stopped at t = 4 s."""
    e = Engine(EngineConfig(n_drones=4, seed=3, fidelity=fidelity, **settings))
    for d in (0, 1, 3):
        e.submit(Takeoff(drone=d, altitude_m=6.0))
    home = e.home_positions
    gotos = [e.submit(Goto(drone=d, x_m=home[d, 0] + 40.0, y_m=home[d, 1], z_m=6.0,
                           speed_mps=2.0)) for d in (0, 1)]
    e.submit(Land(drone=3))
    e.advance(4.0)
    return e, gotos


@pytest.mark.parametrize("fidelity", ["kinematic", "dynamic"])
def test_after_a_script_error_every_flying_drone_lands_and_the_event_names_them(fidelity):
    e, gotos = flying_show(fidelity)
    assert e.armed[[0, 1]].all() and e.armed[3]  # 3 is still climbing at t = 4 s
    rec = e.finish(land_reason="script error")
    auto = [ev for ev in rec.events if ev.kind == EventKind.AUTO_LAND]
    assert len(auto) == 1
    assert auto[0].drones == (0, 1, 3) and auto[0].t_s == pytest.approx(4.0)
    assert auto[0].data == {"reason": "script error"}
    assert rec.state[-1].tolist() == [DroneState.LANDED] * 4
    assert rec.pos[-1, :, 2] == pytest.approx(0.0, abs=0.05)
    assert EventKind.CRASH not in {ev.kind for ev in rec.events}
    assert rec.meta["stopped_by"] == "idle"
    # they came straight down from where they were: ~6 m at 2 m/s after a 1 s hold
    assert 4.0 + 1.0 + 3.0 < rec.t[-1] < 4.0 + 1.0 + 5.0
    for g in gotos:
        assert e.status(g.seq).phase == Phase.FAILED
        assert e.status(g.seq).error.code == ErrorCode.TIME_LIMIT
    moved = np.abs(rec.pos[-1, :2, 0] - e.home_positions[:2, 0])
    assert (moved < 10.0).all()  # the queued 40 m gotos never ran to the end
    landing = rec.state[(rec.t > 4.1) & (rec.t < 5.0)][:, [0, 1]]
    assert (landing == DroneState.LANDING).all()


def test_the_landing_runs_past_the_time_limit_that_stopped_the_script():
    e, _ = flying_show("kinematic", time_limit_s=4.0)
    assert e.time_limit_reached
    rec = e.finish(land_reason="time limit")
    assert [ev.kind for ev in rec.events].count(EventKind.TIME_LIMIT) == 1
    assert rec.state[-1].tolist() == [DroneState.LANDED] * 4
    assert rec.t[-1] > 4.0 + 1.0 + 3.0


def test_a_normal_finish_lands_nobody():
    e, _ = flying_show("kinematic")
    rec = e.finish()
    assert EventKind.AUTO_LAND not in {ev.kind for ev in rec.events}
    assert rec.state[-1, 0] == DroneState.FLYING  # hovering at the end of its goto
    assert rec.pos[-1, 0, 0] == pytest.approx(e.home_positions[0, 0] + 40.0, abs=0.05)


def test_with_nobody_flying_there_is_no_event():
    e = Engine(EngineConfig(n_drones=2, fidelity="kinematic"))
    rec = e.finish(land_reason="script error")
    assert EventKind.AUTO_LAND not in {ev.kind for ev in rec.events}
    assert rec.t[-1] < 0.1
