"""The pipe transport against a ShowHost in a thread (no sandbox): same flight as embedded,
the embedded simulator's errors, a clear TransportError when the pipe breaks."""

from __future__ import annotations

import os
import threading

import pytest

from client_api.errors import NotFlyingError, ShowTimeLimitError, TransportError
from client_api.protocol import Land, Takeoff
from client_api.show import Show, use_show
from client_api.transports.pipe import FRAME_HEADER, PipeTransport, encode_frame
from server.runner.host import ShowHost
from server.sim.config import EngineConfig
from tests.runner.conftest import FLY, assert_same_flight, embedded_recording


def _read_exactly(fd: int, n: int) -> bytes:
    data = b""
    while len(data) < n:
        chunk = os.read(fd, n - len(data))
        if not chunk:
            return data
        data += chunk
    return data


class ThreadHost:
    """A ShowHost serving a PipeTransport over two os.pipe()s from a thread."""

    def __init__(self, config, leader=None) -> None:
        self.host = ShowHost(config, leader)
        req_r, self.req_w = os.pipe()
        self.rep_r, rep_w = os.pipe()
        self.thread = threading.Thread(target=self._serve, args=(req_r, rep_w), daemon=True)
        self.thread.start()

    def _serve(self, req_r: int, rep_w: int) -> None:
        try:
            while len(header := _read_exactly(req_r, FRAME_HEADER.size)) == FRAME_HEADER.size:
                body = _read_exactly(req_r, FRAME_HEADER.unpack(header)[0])
                os.write(rep_w, encode_frame(self.host.handle(body)))
        finally:
            os.close(req_r)
            os.close(rep_w)

    def transport(self) -> PipeTransport:
        return PipeTransport(self.rep_r, self.req_w)


def test_a_script_over_the_pipe_flies_exactly_as_embedded(tmp_path):
    config = EngineConfig(n_drones=4, seed=7)
    served = ThreadHost(config)
    use_show(Show(served.transport()))
    try:
        exec(compile(FLY, "fly.py", "exec"), {"__name__": "__main__"})
    finally:
        use_show(None)
    assert_same_flight(served.host.finish(), embedded_recording(FLY, config, tmp_path))


def test_refusals_and_errors_are_the_embedded_simulators():
    t = ThreadHost(EngineConfig(n_drones=2, time_limit_s=3.0)).transport()
    assert t.n_drones == 2 and t.home_positions.shape == (2, 3)
    show = Show(t)
    with pytest.raises(NotFlyingError, match="drone 1"):
        show._send(Land(drone=1), wait=True)
    with pytest.raises(ValueError, match="does not exist"):
        t.telemetry(5)
    with pytest.raises(KeyError, match="no command with seq 999"):
        t.status(999)
    show._send(Takeoff(drone=0, altitude_m=2.0), wait=True)
    assert t.time_s > 0
    with pytest.raises(ShowTimeLimitError, match="time limit of 3 s"):
        t.sleep(10.0)


def test_a_broken_pipe_is_a_transport_error_the_student_can_read():
    served = ThreadHost(EngineConfig(n_drones=1))
    t = served.transport()
    os.close(served.req_w)  # as if the grader were gone
    served.thread.join(timeout=5)
    with pytest.raises(TransportError, match="connection to the grader's simulator was lost"):
        t.sleep(1.0)


def test_show_from_env_picks_the_pipe_and_names_a_malformed_variable():
    served = ThreadHost(EngineConfig(n_drones=3))
    show = Show.from_env({"SHOWLAB_PIPE_FD": f"{served.rep_r},{served.req_w}"})
    assert isinstance(show.transport, PipeTransport) and show.n_drones == 3
    with pytest.raises(TransportError, match="SHOWLAB_PIPE_FD must be two file descriptors"):
        Show.from_env({"SHOWLAB_PIPE_FD": "seven"})


def test_the_host_refuses_what_is_not_a_client_api_request():
    host = ShowHost(EngineConfig(n_drones=1))
    for body in (b"not json", b'{"type": "recording", "perfect": true}',
                 b'{"type": "sleep", "seconds": 1.0, "time_s": 0.0}'):
        assert b"the grader refused a message" in host.handle(body)
    assert host.refused == 3 and host.engine.time_s == 0.0


def test_a_request_waiting_at_an_onboard_tick_ends_when_the_host_finishes():
    """The script vanished while its on-board code was asked: finish() must not hang."""
    from client_api.protocol import OnboardRequest, Reply, SleepRequest, SubmitRequest, Takeoff

    host = ShowHost(EngineConfig(n_drones=1, fidelity="kinematic"))
    host.handle(SubmitRequest(command=Takeoff(drone=0, altitude_m=2.0)).model_dump_json()
                .encode())
    host.handle(OnboardRequest(drone=0, period_s=0.2).model_dump_json().encode())
    reply = Reply.model_validate_json(host.handle(SleepRequest(seconds=5.0).model_dump_json()
                                                  .encode()))
    assert reply.onboard is not None and reply.onboard.states[0].drone == 0
    assert reply.time_s == pytest.approx(0.2)
    recording = host.finish()
    assert recording.meta["duration_s"] > 0.2 and not host._worker


def test_onboard_setpoints_without_a_tick_are_refused():
    from client_api.protocol import OnboardSetpoints, Reply

    host = ShowHost(EngineConfig(n_drones=1))
    reply = Reply.model_validate_json(host.handle(
        OnboardSetpoints(velocities_mps=[(1.0, 0.0, 0.0)]).model_dump_json().encode()))
    assert reply.error is not None and "no on-board tick" in reply.error.message
