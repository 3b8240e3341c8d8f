"""Framing against its reference, ``websockets``' own protocol: what one side's Framing writes
the other side's protocol reads as the same message, and what the other side's protocol
writes (in any chunking) Framing reads as the same messages and control frames."""

from __future__ import annotations

import random

import pytest
from websockets.frames import Frame, Opcode
from websockets.protocol import Protocol, Side, State

from client_api.transports.framing import Framing

SIZES = [0, 1, 125, 126, 127, 65535, 65536, 70000]
SIDES = [Side.CLIENT, Side.SERVER]


def peer(side: Side, max_size: int | None = None) -> Protocol:
    """An open protocol of the other side (the reference)."""
    return Protocol(Side.SERVER if side is Side.CLIENT else Side.CLIENT, max_size=max_size)


def written(protocol: Protocol) -> bytes:
    return b"".join(protocol.data_to_send())


def chunked(data: bytes, rng: random.Random) -> list[bytes]:
    """``data`` cut at random places (some chunks a byte long)."""
    cuts = sorted(rng.sample(range(1, len(data)), min(len(data) - 1, 6))) if len(data) > 1 else []
    return [data[a:b] for a, b in zip([0, *cuts], [*cuts, len(data)], strict=True)]


def payload(size: int, rng: random.Random) -> bytes:
    return bytes(rng.choice(b"abcdefghij{}[]:,\"0123456789") for _ in range(size))


@pytest.mark.parametrize("side", SIDES)
@pytest.mark.parametrize("size", SIZES)
def test_a_message_framing_writes_reads_as_the_same_text_message(side, size):
    rng = random.Random(size)
    text = payload(size, rng)
    reader = peer(side)
    reader.receive_data(Framing(Protocol(side), None).encode_text(text))
    (frame,) = reader.events_received()
    assert (frame.opcode, frame.fin, frame.data) == (Opcode.TEXT, True, text)
    assert reader.parser_exc is None


@pytest.mark.parametrize("side", SIDES)
def test_messages_the_peer_writes_are_read_in_order_however_they_are_chunked(side):
    rng = random.Random(1)
    writer, framing = peer(side), Framing(Protocol(side), None)
    texts = [payload(rng.choice(SIZES), rng) for _ in range(12)]
    for text in texts:
        writer.send_text(text) if rng.random() < 0.7 else writer.send_binary(text)
    received = []
    for chunk in chunked(written(writer), rng):
        received += framing.receive(chunk)
    assert received == texts


@pytest.mark.parametrize("side", SIDES)
def test_pings_and_fragmented_messages_go_through_the_protocol(side):
    writer, protocol = peer(side), Protocol(side)
    framing = Framing(protocol, None)
    writer.send_text(b"first")
    writer.send_text(b"frag", fin=False)
    writer.send_ping(b"are you there")
    writer.send_continuation(b"mented", fin=True)
    writer.send_text(b"last")
    received = []
    for byte in written(writer):  # a byte at a time
        received += framing.receive(bytes([byte]))
    assert [r for r in received if isinstance(r, bytes)] == [b"first", b"fragmented", b"last"]
    (ping,) = [r for r in received if isinstance(r, Frame)]
    assert ping.opcode is Opcode.PING
    writer.receive_data(written(protocol))  # the protocol answered it
    (pong,) = writer.events_received()
    assert (pong.opcode, pong.data) == (Opcode.PONG, b"are you there")


@pytest.mark.parametrize("side", SIDES)
def test_a_close_frame_reaches_the_caller_and_stops_sending(side):
    writer, protocol = peer(side), Protocol(side)
    framing = Framing(protocol, None)
    writer.send_close(1000, "done")
    (close,) = framing.receive(written(writer))
    assert close.opcode is Opcode.CLOSE
    assert protocol.state is State.CLOSING and not framing.can_send()
    writer.receive_data(written(protocol))  # the closing handshake answered
    assert writer.close_rcvd is not None and writer.close_rcvd.code == 1000


@pytest.mark.parametrize("side", SIDES)
def test_a_message_over_the_size_limit_fails_the_connection_with_1009(side):
    writer, protocol = peer(side), Protocol(side, max_size=100)
    framing = Framing(protocol, 100)
    writer.send_text(b"x" * 50)
    writer.send_text(b"y" * 101)
    writer.send_text(b"z" * 10)
    data = written(writer)
    received = framing.receive(data[:120]) + framing.receive(data[120:])
    assert received == [b"x" * 50]  # nothing of the big one, nor after it
    assert protocol.parser_exc is not None and protocol.close_sent.code == 1009


def test_a_server_refuses_an_unmasked_frame_as_the_protocol_does():
    protocol = Protocol(Side.SERVER)
    framing = Framing(protocol, None)
    unmasked = Framing(Protocol(Side.SERVER), None).encode_text(b"hello")  # a server's frame
    assert framing.receive(unmasked) == []
    assert protocol.parser_exc is not None and protocol.close_sent.code == 1002


def test_the_eof_ends_the_connection_through_the_protocol():
    protocol = Protocol(Side.CLIENT)
    framing = Framing(protocol, None)
    assert framing.receive(b"\x81") == []  # half a header
    assert framing.receive_eof() == []
    assert protocol.state is State.CLOSED
