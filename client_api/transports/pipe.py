"""The grader's pipe: a sandboxed script talks to the trusted simulator over two inherited fds.

``SHOWLAB_PIPE_FD="R,W"`` names them: the script writes requests to ``W`` and reads replies
from ``R``. Each message is one frame — a 4-byte big-endian length, then that many bytes of
JSON of a :mod:`client_api.protocol` model (a ``Request`` up, a ``Reply`` down). The exchange
is strictly one reply per request, so every call blocks until the host, which owns the engine
and its clock, has done it: the script behaves exactly as on the embedded simulator.
"""

from __future__ import annotations

import os
import struct

from client_api.errors import TransportError
from client_api.protocol import Hello
from client_api.transports.wire import RequestTransport

#: The environment variable naming the pipe's fds, ``"READ_FD,WRITE_FD"`` (the script's view).
PIPE_FD_ENV = "SHOWLAB_PIPE_FD"

#: A frame's header: the body's length in bytes, big-endian unsigned 32 bits.
FRAME_HEADER = struct.Struct(">I")

#: Largest frame either side accepts, bytes (a request is a few hundred bytes; a hello reply
#: for 100 000 drones is about 7 MB).
MAX_FRAME_BYTES = 16 * 1024 * 1024

_LOST = ("the connection to the grader's simulator was lost ({}); the grader stopped the run "
         "or the script closed the pipe's file descriptors")


def encode_frame(body: bytes) -> bytes:
    """``body`` with its length header."""
    return FRAME_HEADER.pack(len(body)) + body


def parse_fds(value: str) -> tuple[int, int]:
    """``"R,W"`` as two fds; a TransportError naming the variable if it is malformed."""
    try:
        read_fd, write_fd = (int(part) for part in value.split(","))
    except ValueError:
        raise TransportError(
            f"{PIPE_FD_ENV} must be two file descriptors 'READ,WRITE', got {value!r}") from None
    return read_fd, write_fd


class PipeTransport(RequestTransport):
    """The script's end of the pipe. Show time and the drones live in the host process."""

    def __init__(self, read_fd: int, write_fd: int) -> None:
        super().__init__()
        try:
            self._reader = os.fdopen(read_fd, "rb", buffering=65536, closefd=False)
            self._writer = os.fdopen(write_fd, "wb", buffering=65536, closefd=False)
        except OSError as exc:
            raise TransportError(_LOST.format(exc)) from None
        self._describe(self._call(Hello()).show)

    @classmethod
    def from_env_value(cls, value: str) -> PipeTransport:
        """The transport for a ``SHOWLAB_PIPE_FD`` value."""
        return cls(*parse_fds(value))

    def _exchange(self, body: bytes) -> bytes:
        """One frame out, one frame back."""
        try:
            self._writer.write(encode_frame(body))
            self._writer.flush()
            header = self._reader.read(FRAME_HEADER.size)
            if len(header) < FRAME_HEADER.size:
                raise TransportError(_LOST.format("the pipe was closed"))
            (size,) = FRAME_HEADER.unpack(header)
            if size > MAX_FRAME_BYTES:
                raise TransportError(_LOST.format(f"a reply of {size} bytes is not valid"))
            reply = self._reader.read(size)
        except OSError as exc:
            raise TransportError(_LOST.format(exc)) from None
        if len(reply) < size:
            raise TransportError(_LOST.format("the pipe was closed mid-reply"))
        return reply
