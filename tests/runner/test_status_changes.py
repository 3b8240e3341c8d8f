"""Every reply carries the statuses that changed: the script's side keeps each command's
status as the host has it, so reading one costs no round trip, through successes, lost
links, crashes and the time limit; a command the script did not send is asked of the host."""

from __future__ import annotations

import json
from collections import Counter

import pytest

from client_api.protocol import ErrorCode, Goto, Hello, Phase, SetLed, Takeoff
from client_api.transports.wire import RequestTransport
from server.runner.host import ShowHost
from server.sim.config import EngineConfig, LinkConfig
from server.sim.engine import Engine
from tests.runner.test_leader import PATH


class InProcess(RequestTransport):
    """The wire's client side talking to a ShowHost in this process; counts the requests by
    type, and :meth:`check` compares each kept status with the host's."""

    def __init__(self, host: ShowHost) -> None:
        super().__init__()
        self.host = host
        self.kinds: Counter[str] = Counter()
        self.seen: set[Phase] = set()
        self.codes: set[ErrorCode] = set()
        self._describe(self._call(Hello()).show)

    def _exchange(self, body: bytes) -> bytes:
        self.kinds[json.loads(body)["type"]] += 1
        return self.host.handle(body)

    def check(self) -> None:
        for seq in self._statuses:
            mine, hosts = self.status(seq), self.host.engine.status(seq)
            assert mine == hosts, (seq, mine, hosts)
            self.seen.add(mine.phase)
            if mine.error is not None:
                self.codes.add(mine.error.code)


def test_the_kept_statuses_are_the_hosts_after_every_request_through_losses_crashes_and_the_limit():
    config = EngineConfig(n_drones=6, seed=3, grid_spacing_m=4.0, time_limit_s=12.0,
                          link=LinkConfig(loss_prob=0.12, max_retries=1))
    t = InProcess(ShowHost(config))
    home = t.home_positions
    seqs = [t.submit(Takeoff(drone=d, altitude_m=2.0)).seq for d in range(6)]
    seqs += [t.submit(SetLed(drone=d, r=255, g=0, b=d)).seq for d in range(6)]
    t.check()
    # drones 0 and 1 swap places at one height (they collide); the rest fly a square
    seqs.append(t.submit(Goto(drone=0, x_m=home[1][0], y_m=home[1][1], z_m=2.0,
                              speed_mps=6.0)).seq)
    seqs.append(t.submit(Goto(drone=1, x_m=home[0][0], y_m=home[0][1], z_m=2.0,
                              speed_mps=6.0)).seq)
    for leg in range(4):
        for d in range(2, 6):
            x, y, _ = home[d]
            seqs.append(t.submit(Goto(drone=d, x_m=x + 3.0 * (leg % 2), y_m=y + 3.0 * (leg // 2),
                                      z_m=2.0, speed_mps=2.0)).seq)
    while t.time_s < config.time_limit_s - 3.0:
        pending = [s for s in seqs if t.status(s).phase not in (Phase.DONE, Phase.FAILED)]
        if pending:
            t.poll(pending[0])
        else:
            t.sleep(0.3)
        t.check()
    for d in range(6):  # too far to fly before the limit
        seqs.append(t.submit(Goto(drone=d, x_m=home[d][0], y_m=home[d][1] + 20.0, z_m=2.0,
                                  speed_mps=2.0)).seq)
    assert t.wait_finished(seqs, None)  # the limit fails every command still outstanding
    assert t.time_s == pytest.approx(config.time_limit_s)
    t.check()
    assert t.kinds["status"] == 0  # every status above was read from the kept ones
    assert {Phase.DONE, Phase.FAILED} <= t.seen
    assert {ErrorCode.CRASHED, ErrorCode.TIME_LIMIT} <= t.codes
    assert ErrorCode.LINK_LOST in t.codes or ErrorCode.FAILSAFE in t.codes


def test_a_command_the_script_did_not_send_is_asked_of_the_host_and_the_leaders_never_come():
    config = EngineConfig(n_drones=3, seed=1, fidelity="kinematic", time_limit_s=40.0)
    host = ShowHost(config, PATH)
    changed = []
    handle = host.handle

    def watched(body: bytes) -> bytes:
        reply = handle(body)
        changed.extend(json.loads(reply)["changed"])
        return reply

    host.handle = watched
    t = InProcess(host)
    # the leader's take-off went in at 0 s, as seq 0: the script never sent it
    mine = t.submit(Takeoff(drone=0, altitude_m=2.0))
    assert mine.seq == 1
    assert t.wait_finished([mine.seq], 10.0) and t.status(mine.seq).phase is Phase.DONE
    assert t.kinds["status"] == 0
    leaders = t.status(0)
    assert t.kinds["status"] == 1 and leaders == host.engine.status(0)
    assert leaders.drone == PATH.drone and leaders.delivered_at_s is not None  # it changed
    assert changed and all(s["drone"] != PATH.drone for s in changed)
    with pytest.raises(KeyError, match="no command with seq 99"):
        t.status(99)


def test_the_station_gives_each_changed_status_once_and_only_once_tracking():
    e = Engine(EngineConfig(n_drones=2, seed=7, fidelity="kinematic"))
    up = e.submit(Takeoff(drone=0, altitude_m=2.0))
    e.run_until(lambda: e.status(up.seq).phase is Phase.DONE, timeout_s=10.0)
    e.track_status_changes()
    assert e.status_changes() == []  # what happened before tracking is not kept
    led = e.submit(SetLed(drone=0, r=1, g=2, b=3))
    over = e.submit(Goto(drone=0, x_m=3.0, y_m=0.0, z_m=2.0, speed_mps=2.0))
    assert e.status_changes() == []  # submitting changes no status
    e.run_until(lambda: e.status(over.seq).phase is Phase.DONE, timeout_s=10.0)
    changes = e.status_changes()
    assert [s.seq for s in changes] == [led.seq, over.seq]  # delivered then done: once each
    assert changes == [e.status(led.seq), e.status(over.seq)]
    assert e.status_changes() == []
