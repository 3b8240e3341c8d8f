"""A live session's data frames, read and written without a pass through ``websockets``.

A live session is one request, one reply, over and over: two whole (unfragmented) text
messages of a few hundred bytes per call. ``websockets``' sans-I/O :class:`Protocol` handles
each through a generator parser and a dataclass per frame: a few microseconds when its code
is in the CPU's caches, but each message is the first thing a process runs after waking from
its socket, and on a loaded machine (30 sessions, 60 processes, 2 cores) that code runs cold:
it cost about a third of a request's CPU on both ends (docs/live.md, "Measured").
:class:`Framing` encodes and decodes those messages itself (RFC 6455 section 5.2: a 2-10 byte
header, the client's 4-byte mask) and leaves everything else to the protocol it wraps: control
frames (it answers pings, runs the closing handshake), fragmented messages, frames it does not
expect (wrong masking, reserved bits: the protocol fails the connection with the right close
code) and messages over the size limit.

Invariants: bytes go to the protocol a whole frame at a time, so its parser is always at a
frame boundary when :class:`Framing` decides; once a frame too big to hold (over the size
limit) has started, every byte goes to the protocol for the rest of the connection.
"""

from __future__ import annotations

import os
import struct

from websockets.frames import Frame, Opcode
from websockets.protocol import Protocol, Side, State

try:  # the C extension ``websockets`` ships in its wheels
    from websockets.speedups import apply_mask
except ImportError:  # pragma: no cover - a source build without a compiler
    from websockets.utils import apply_mask

_FIN = 0x80
_RESERVED = 0x70
_OPCODE = 0x0F
_MASKED = 0x80
_LENGTH = 0x7F
_TEXT_HEAD = _FIN | Opcode.TEXT.value
_DATA_OPCODES = (Opcode.TEXT.value, Opcode.BINARY.value)


class Framing:
    """The frames of one open connection, on top of its ``websockets`` protocol."""

    def __init__(self, protocol: Protocol, max_size: int | None) -> None:
        """``protocol``: the connection's, open; ``max_size``: the largest message taken,
        bytes (None: any), as the protocol was told."""
        self.protocol = protocol
        #: Frames from a client are masked, and a client masks what it sends.
        self._client = protocol.side is Side.CLIENT
        self._max_size = max_size
        self._buffer = bytearray()
        self._direct = True
        #: The parts of a fragmented message the protocol is passing on.
        self._fragments: list[bytes] = []

    def encode_text(self, payload: bytes) -> bytes:
        """One whole text message as a frame to write (the connection must be open: see
        :meth:`can_send`)."""
        size = len(payload)
        masked = _MASKED if self._client else 0
        if size < 126:
            head = struct.pack("!BB", _TEXT_HEAD, masked | size)
        elif size < 65536:
            head = struct.pack("!BBH", _TEXT_HEAD, masked | 126, size)
        else:
            head = struct.pack("!BBQ", _TEXT_HEAD, masked | 127, size)
        if not self._client:
            return head + payload
        mask = os.urandom(4)
        return head + mask + apply_mask(payload, mask)

    def can_send(self) -> bool:
        """Whether a data frame may be sent now (the connection is open and no fragmented
        message is being sent)."""
        protocol = self.protocol
        return protocol.state is State.OPEN and not protocol.expect_continuation_frame

    def receive(self, data: bytes) -> list[bytes | Frame]:
        """Take bytes read from the socket; what they complete, in order: each whole message's
        payload (``bytes``: a text message's UTF-8, a binary one's bytes) and each control
        frame the protocol parsed (then send its ``data_to_send()``: pongs, the closing
        handshake)."""
        if not self._direct:
            return self._to_protocol(data)
        buffer = self._buffer
        buffer += data
        received: list[bytes | Frame] = []
        while True:
            header = self._header()
            if header is None or header[1] > len(buffer):
                return received  # the frame is not whole yet
            head, size = header
            if size < 0:  # bigger than the limit: the protocol refuses it as it arrives
                self._direct = False
                received += self._to_protocol(bytes(buffer))
                buffer.clear()
                return received
            frame = bytes(buffer[:size])
            del buffer[:size]
            payload = self._payload(frame, head)
            if payload is None:
                received += self._to_protocol(frame)
            else:
                received.append(payload)

    def receive_eof(self) -> list[bytes | Frame]:
        """The socket ended: what the protocol makes of it (a partial frame is lost)."""
        self.protocol.receive_eof()
        return self.messages(self.protocol.events_received())

    def messages(self, events: list) -> list[bytes | Frame]:
        """The protocol's ``events``, its data frames joined into messages' payloads."""
        received: list[bytes | Frame] = []
        for event in events:
            if not isinstance(event, Frame):
                continue
            if event.opcode in (Opcode.TEXT, Opcode.BINARY, Opcode.CONT):
                self._fragments.append(event.data)
                if event.fin:
                    received.append(b"".join(self._fragments))
                    self._fragments.clear()
            else:
                received.append(event)
        return received

    # ------------------------------------------------------------------ parsing
    def _header(self) -> tuple[int, int] | None:
        """The frame the buffer starts with: the bytes of its header before the mask (2, 4 or
        10) and its whole size, bytes (-1: its payload is over the size limit); None while the
        header is not whole."""
        buffer = self._buffer
        if len(buffer) < 2:
            return None
        length = buffer[1] & _LENGTH
        head = 2
        if length == 126:
            head = 4
            if len(buffer) < head:
                return None
            length = int.from_bytes(buffer[2:4], "big")
        elif length == 127:
            head = 10
            if len(buffer) < head:
                return None
            length = int.from_bytes(buffer[2:10], "big")
        if self._max_size is not None and length > self._max_size:
            return head, -1
        return head, head + (4 if buffer[1] & _MASKED else 0) + length

    def _payload(self, frame: bytes, head: int) -> bytes | None:
        """The payload of a frame (``head``: its header's bytes before the mask) that is a
        whole data message, or None if the protocol must take it (a control frame, a
        fragment, a reserved bit, the wrong masking for its side)."""
        first, second = frame[0], frame[1]
        if (first & (_FIN | _RESERVED) != _FIN or first & _OPCODE not in _DATA_OPCODES
                or bool(second & _MASKED) == self._client
                or self.protocol.current_size is not None or self.protocol.state is not State.OPEN):
            return None
        if self._client:
            return frame[head:]
        return apply_mask(frame[head + 4:], frame[head:head + 4])

    def _to_protocol(self, data: bytes) -> list[bytes | Frame]:
        self.protocol.receive_data(data)
        return self.messages(self.protocol.events_received())
