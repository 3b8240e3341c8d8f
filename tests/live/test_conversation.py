"""The worker's end of the WebSocket (server.sessions.conversation) over a socket pair, with
``websockets``' client protocol at the other end: messages, pings, the idle timeout, the
script going or speaking out of turn mid-request; and the message bucket a user's worker
processes share."""

from __future__ import annotations

import os
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import pytest
from websockets.frames import Frame, Opcode
from websockets.protocol import Protocol, Side

from server.sessions.conversation import (
    DISCONNECTED,
    OUT_OF_TURN,
    Conversation,
    End,
    Over,
    Rules,
    converse,
)
from server.sessions.limits import MessageRate, SessionLimitReached
from server.sessions.process import worker_context


class Script:
    """The script's end: a client protocol over the other socket of the pair."""

    def __init__(self, sock: socket.socket) -> None:
        self.sock = sock
        self.protocol = Protocol(Side.CLIENT)

    def send(self, text: str) -> None:
        self.protocol.send_text(text.encode())
        self._flush()

    def frames(self, timeout_s: float = 5.0) -> list[Frame]:
        """The frames that came within ``timeout_s`` (answering pings, as a client does)."""
        self.sock.settimeout(timeout_s)
        data = self.sock.recv(65536)
        if data:
            self.protocol.receive_data(data)
        else:
            self.protocol.receive_eof()
        frames = [e for e in self.protocol.events_received() if isinstance(e, Frame)]
        self._flush()
        return frames

    def _flush(self) -> None:
        for data in self.protocol.data_to_send():
            if data:
                self.sock.sendall(data)


@dataclass
class Pair:
    ours: socket.socket     # the worker's end (non-blocking, as a handed socket is)
    script: Script
    pipe: int               # the worker's pipe from the server: read end
    pipe_w: int             # and its write end

    def talk(self, rules: Rules, unparsed: bytes = b"",
             on_pipe: Callable[[], None] | None = None) -> Conversation:
        """The worker's conversation on ``ours`` (the pipe must stay silent unless
        ``on_pipe`` serves it)."""
        return Conversation(self.ours, unparsed, rules, self.pipe, on_pipe or ignore)


@pytest.fixture
def pair():
    ours, theirs = socket.socketpair()
    ours.setblocking(False)
    pipe_r, pipe_w = os.pipe()
    yield Pair(ours, Script(theirs), pipe_r, pipe_w)
    for s in (ours, theirs):
        s.close()
    os.close(pipe_r)
    os.close(pipe_w)


def ignore() -> None:
    raise AssertionError("the pipe was not written")


def test_messages_in_order_and_replies_out(pair):
    script = pair.script
    talk = pair.talk(Rules(idle_timeout_s=5.0))
    script.send("one")
    script.send("two")
    assert talk.next_message() == b"one"
    assert talk.next_message() == b"two"
    talk.send(b"reply")
    assert [f.data for f in script.frames()] == [b"reply"]


def test_bytes_the_server_had_read_come_first(pair):
    early = Protocol(Side.CLIENT)
    early.send_text(b"early")
    talk = pair.talk(Rules(idle_timeout_s=5.0), b"".join(early.data_to_send()))
    assert talk.next_message() == b"early"


def test_silence_past_the_idle_timeout_ends_it(pair):
    talk = pair.talk(Rules(idle_timeout_s=0.3, ping_interval_s=None))
    started = time.monotonic()
    with pytest.raises(Over) as over:
        talk.next_message()
    assert 0.3 <= time.monotonic() - started < 2.0
    assert over.value.args[0].status == "idle"
    assert "sent nothing for 0.3 s (the server's idle timeout" in over.value.args[0].reason


def test_a_silent_script_is_pinged_and_ended_if_it_does_not_answer(pair):
    script = pair.script
    talk = pair.talk(Rules(idle_timeout_s=30.0, ping_interval_s=0.2,
                                         ping_timeout_s=0.3))
    with pytest.raises(Over) as over:
        talk.next_message()
    assert over.value.args[0] == End("disconnected", "the script's connection stopped "
                                                     "answering pings (none for 0.3 s)")
    assert [f.opcode for f in script.frames()] == [Opcode.PING]


def test_a_script_that_answers_pings_stays(pair):
    script = pair.script
    talk = pair.talk(Rules(idle_timeout_s=1.5, ping_interval_s=0.2,
                                         ping_timeout_s=0.3))
    answered: list[Frame] = []

    def answer() -> None:
        while True:
            try:
                frames = script.frames(timeout_s=3.0)
            except OSError:
                return
            answered.extend(f for f in frames if f.opcode is Opcode.PING)

    answering = threading.Thread(target=answer, daemon=True)
    answering.start()
    with pytest.raises(Over) as over:  # ends by the idle timeout, not a missed pong
        talk.next_message()
    assert over.value.args[0].status == "idle"
    assert len(answered) >= 3


def test_the_pipe_is_served_while_waiting(pair):
    script, pipe = pair.script, pair.pipe
    os.write(pair.pipe_w, b"x")
    served = []

    def on_pipe() -> None:
        served.append(os.read(pipe, 1))
        script.send("after")

    talk = pair.talk(Rules(idle_timeout_s=5.0), on_pipe=on_pipe)
    assert talk.next_message() == b"after"
    assert served == [b"x"]


def test_a_message_mid_request_ends_it(pair):
    script = pair.script
    talk = pair.talk(Rules(idle_timeout_s=5.0))
    talk.check()  # nothing came: the request goes on
    script.send("too soon")
    time.sleep(0.05)
    with pytest.raises(Over) as over:
        talk.check()
    assert over.value.args[0] == End("ended", OUT_OF_TURN)


def test_the_script_going_mid_request_ends_it(pair):
    script = pair.script
    talk = pair.talk(Rules(idle_timeout_s=5.0))
    script.sock.close()
    time.sleep(0.05)
    with pytest.raises(Over) as over:
        talk.check()
    assert over.value.args[0] == End("disconnected", DISCONNECTED)


class EchoFlight:
    """A flight answering each body with itself; finishes on b"finish"."""

    def handle(self, body: bytes):
        return body.upper(), body == b"finish", ("kept" if body == b"finish" else None)

    def refusal(self, kind: str, message: str) -> bytes:
        return f"{kind}: {message}".encode()


def test_converse_answers_until_the_show_finishes_and_leaves_its_reply_to_the_server(pair):
    script = pair.script
    count = []
    script.send("one")
    script.send("finish")
    end = converse(pair.talk(Rules(idle_timeout_s=5.0)), EchoFlight(),
                   MessageRate(100.0), lambda: count.append(1))
    assert end == End("finished", "the script finished its show", b"FINISH", "kept")
    assert [f.data for f in script.frames()] == [b"ONE"]  # the last reply is the server's
    assert len(count) == 2


def test_converse_refuses_a_message_over_the_rate_and_goes_on(pair):
    script = pair.script
    for text in ("one", "two", "three"):
        script.send(text)
    script.sock.shutdown(socket.SHUT_WR)
    end = converse(pair.talk(Rules(idle_timeout_s=5.0)), EchoFlight(),
                   MessageRate(2.0, clock=lambda: 0.0), lambda: None)
    assert end == End("disconnected", DISCONNECTED)
    replies = []
    while len(replies) < 3:
        replies += [f.data for f in script.frames()]
    assert replies[:2] == [b"ONE", b"TWO"]
    assert replies[2].startswith(b"limit: more than 2 messages per second")


def _take_many(rate: MessageRate, n: int, taken) -> None:
    for _ in range(n):
        try:
            rate.take()
        except SessionLimitReached:
            continue
        with taken.get_lock():
            taken.value += 1


def test_a_shared_bucket_is_one_bucket_across_processes():
    context = worker_context()
    rate = MessageRate.shared(50.0, context)
    taken = context.Value("i", 0)
    procs = [context.Process(target=_take_many, args=(rate, 200, taken)) for _ in range(2)]
    started = time.monotonic()
    for p in procs:
        p.start()
    for p in procs:
        p.join(timeout=60)
    elapsed = time.monotonic() - started
    # one bucket: a burst of 50 plus what refilled meanwhile, not 50 per process
    assert 50 <= taken.value <= 50 + 50 * elapsed + 1
    assert taken.value < 100 or elapsed > 1.0
