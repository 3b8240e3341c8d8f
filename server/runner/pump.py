"""The host's I/O loop for one sandboxed run: request frames in, replies out, output captured.

One thread polls the request pipe, the script's stdout and stderr, and a pidfd of the sandbox
process, until that process exits or the wall-clock deadline passes. Replies are written
blocking (a script that never reads them is cut off by the deadline's kill, which breaks the
write). Output beyond the cap is read and thrown away, so a script printing gigabytes never
blocks on a full pipe and never costs the host memory.
"""

from __future__ import annotations

import errno
import os
import select
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from client_api.transports.pipe import FRAME_HEADER, MAX_FRAME_BYTES, encode_frame

_CHUNK = 1 << 16


@dataclass
class CapturedOutput:
    """The first ``cap`` bytes of a stream and the count of all of them."""

    cap: int
    data: bytearray = field(default_factory=bytearray)
    total: int = 0

    def feed(self, chunk: bytes) -> None:
        room = self.cap - len(self.data)
        if room > 0:
            self.data += chunk[:room]
        self.total += len(chunk)

    def text(self) -> str:
        """The kept bytes as text, with a note of what was cut."""
        text = self.data.decode("utf-8", errors="replace")
        if self.total > len(self.data):
            text += (f"\n[... {self.total - len(self.data)} more bytes cut: output is capped "
                     f"at {self.cap} bytes per stream]\n")
        return text


@dataclass
class PumpResult:
    timed_out: bool
    #: Why the host stopped the script early: it sent what cannot be a request frame.
    violation: str | None
    #: time.monotonic() of the first request (the sandbox is up and talking), or None.
    first_request_at: float | None
    stdout: CapturedOutput
    stderr: CapturedOutput


def pump(*, pidfd: int, requests_fd: int, replies_fd: int, stdout_fd: int, stderr_fd: int,
         handle: Callable[[bytes], bytes], deadline: float, output_cap: int) -> PumpResult:
    """Serve the script until its process exits, it sends what cannot be a request frame
    (``violation``; the caller then kills it), or the deadline (``timed_out``).

    ``handle`` maps a request body to a reply body. The fds are the host's ends; none is closed
    here.
    """
    out, err = CapturedOutput(output_cap), CapturedOutput(output_cap)
    streams = {stdout_fd: out, stderr_fd: err}
    poller = select.poll()
    for fd in (requests_fd, stdout_fd, stderr_fd):
        os.set_blocking(fd, False)
        poller.register(fd, select.POLLIN)
    poller.register(pidfd, select.POLLIN)
    pending = bytearray()
    first_request_at = None
    violation = None
    while True:
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            return PumpResult(True, violation, first_request_at, out, err)
        exited = False
        for fd, _ in poller.poll(remaining * 1000):
            if fd == pidfd:
                exited = True
                continue
            chunk = _read(fd)
            if chunk is None:
                continue
            if not chunk:
                poller.unregister(fd)
            elif fd in streams:
                streams[fd].feed(chunk)
            else:
                pending += chunk
                first_request_at = first_request_at or time.monotonic()
                violation = _serve_frames(pending, handle, replies_fd)
        if exited or violation is not None:  # a violation ends the run: the caller kills it
            for fd, stream in streams.items():
                _drain(fd, stream)
            return PumpResult(False, violation, first_request_at, out, err)


def _serve_frames(pending: bytearray, handle: Callable[[bytes], bytes],
                  replies_fd: int) -> str | None:
    """Answer every complete frame in ``pending`` (consumed); a reason if one is not valid."""
    while len(pending) >= FRAME_HEADER.size:
        (size,) = FRAME_HEADER.unpack_from(pending)
        if size > MAX_FRAME_BYTES:
            return (f"the script sent a message of {size} bytes down the grader's pipe "
                    f"(at most {MAX_FRAME_BYTES}); only client_api may use the pipe")
        end = FRAME_HEADER.size + size
        if len(pending) < end:
            return None
        body = bytes(pending[FRAME_HEADER.size:end])
        del pending[:end]
        if not _write_all(replies_fd, encode_frame(handle(body))):
            return None  # the script is gone; the process exit ends the loop
    return None


def _read(fd: int) -> bytes | None:
    """A chunk; b"" at end of file; None when nothing is there yet."""
    try:
        return os.read(fd, _CHUNK)
    except BlockingIOError:
        return None
    except OSError as exc:
        if exc.errno == errno.EIO:
            return b""
        raise


def _drain(fd: int, stream: CapturedOutput) -> None:
    """Read what is left in a stream without waiting (a surviving child may hold it open)."""
    while chunk := _read(fd):
        stream.feed(chunk)


def _write_all(fd: int, data: bytes) -> bool:
    """Write ``data`` blocking; False if the script's end is closed."""
    view = memoryview(data)
    try:
        while view:
            view = view[os.write(fd, view):]
    except BrokenPipeError:
        return False
    return True
