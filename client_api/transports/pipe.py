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
from collections.abc import Sequence

import numpy as np

from client_api.errors import TransportError, error_from_wire
from client_api.protocol import (
    Command,
    CommandError,
    CommandStatus,
    FinishRequest,
    Hello,
    Reply,
    ReplyError,
    ScriptEnded,
    SleepRequest,
    StatusRequest,
    SubmitRequest,
    Telemetry,
    TelemetryRequest,
    WaitFinishedRequest,
)
from client_api.transports.base import Transport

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


class PipeTransport(Transport):
    """The script's end of the pipe. Show time and the drones live in the host process."""

    def __init__(self, read_fd: int, write_fd: int) -> None:
        try:
            self._reader = os.fdopen(read_fd, "rb", buffering=65536, closefd=False)
            self._writer = os.fdopen(write_fd, "wb", buffering=65536, closefd=False)
        except OSError as exc:
            raise TransportError(_LOST.format(exc)) from None
        self._time_s = 0.0
        info = self._call(Hello()).show
        if info is None:
            raise TransportError("the grader did not describe the show in its first reply")
        self.n_drones = info.n_drones
        self._home = np.array(info.home_positions_m, dtype=np.float64).reshape(-1, 3)

    @classmethod
    def from_env_value(cls, value: str) -> PipeTransport:
        """The transport for a ``SHOWLAB_PIPE_FD`` value."""
        return cls(*parse_fds(value))

    # ------------------------------------------------------------ the interface
    @property
    def time_s(self) -> float:
        return self._time_s

    @property
    def home_positions(self) -> np.ndarray:
        return self._home.copy()

    def submit(self, command: Command) -> CommandStatus:
        return self._call(SubmitRequest(command=command)).status

    def status(self, seq: int) -> CommandStatus:
        return self._call(StatusRequest(seq=seq)).status

    def wait_finished(self, seqs: Sequence[int], timeout_s: float | None) -> bool:
        return bool(self._call(WaitFinishedRequest(seqs=list(seqs), timeout_s=timeout_s)).finished)

    def sleep(self, seconds: float) -> None:
        self._call(SleepRequest(seconds=seconds))

    def telemetry(self, drone: int) -> Telemetry:
        return self._call(TelemetryRequest(drone=drone)).telemetry

    def finish(self, land_reason: str | None = None):
        """End the show; the recording stays with the grader, so this returns None.
        ``land_reason`` is not sent: the grader lands the drones by the outcome it sees."""
        self._call(FinishRequest())
        return None

    def report_end(self, ended: ScriptEnded) -> None:
        """Tell the host how the script ended (its last message; the host may then stop)."""
        self._call(ended)

    # --------------------------------------------------------------- the wire
    def _call(self, request) -> Reply:
        """Send one request, block for its reply, raise the error it carries."""
        try:
            self._writer.write(encode_frame(request.model_dump_json().encode()))
            self._writer.flush()
            header = self._reader.read(FRAME_HEADER.size)
            if len(header) < FRAME_HEADER.size:
                raise TransportError(_LOST.format("the pipe was closed"))
            (size,) = FRAME_HEADER.unpack(header)
            if size > MAX_FRAME_BYTES:
                raise TransportError(_LOST.format(f"a reply of {size} bytes is not valid"))
            body = self._reader.read(size)
        except OSError as exc:
            raise TransportError(_LOST.format(exc)) from None
        if len(body) < size:
            raise TransportError(_LOST.format("the pipe was closed mid-reply"))
        reply = Reply.model_validate_json(body)
        self._time_s = reply.time_s
        if reply.error is not None:
            raise _exception(reply.error)
        return reply


_KINDS: dict[str, type[Exception]] = {"ValueError": ValueError, "KeyError": KeyError}


def _exception(error: ReplyError) -> Exception:
    """The exception the embedded simulator would have raised for this refusal."""
    if error.code is not None:
        return error_from_wire(CommandError(code=error.code, message=error.message))
    return _KINDS.get(error.kind, TransportError)(error.message)
