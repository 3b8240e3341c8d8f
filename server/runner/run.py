"""``run_sandboxed``: one untrusted script, flown in a sandbox against the trusted simulator.

The engine, its clock and the recording stay in this process (:class:`ShowHost`); the script
runs in :func:`server.runner.sandbox.start` and reaches the engine only through the pipe. The
worker scores the returned recording; nothing the script does can change it other than through
its commands.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field

from planner.findings import Outcome, ScriptOutcome
from server.runner.host import ShowHost
from server.runner.leader import LeaderPath
from server.runner.outcome import decide
from server.runner.pump import pump
from server.runner.sandbox import Isolation, Limits, Mode, SandboxStartError, start


@dataclass
class SandboxResult:
    """What one sandboxed run produced. Times are wall-clock seconds."""

    #: The show as flown (``planner.recording.Recording``), finished by the host.
    recording: object
    outcome: Outcome
    #: For the student: why the run ended so.
    message: str
    traceback_text: str | None
    #: The script's output, each capped at ``Limits.output_bytes`` (a note says what was cut).
    stdout: str
    stderr: str
    stdout_bytes: int
    stderr_bytes: int
    returncode: int | None
    isolation: Isolation
    #: ``startup_s`` (start to first request), ``script_s`` (until the script ended),
    #: ``finish_s`` (the host finishing the show), ``total_s``; and the CPU seconds of the
    #: host's thread (not the script's): ``start_cpu_s`` (launching the sandbox),
    #: ``serve_cpu_s`` (the pump and the engine answering requests), ``finish_cpu_s``
    #: (tearing the sandbox down, finishing the show).
    timings: dict[str, float] = field(default_factory=dict)
    #: Requests the host served, and those it refused as malformed.
    requests: int = 0
    refused_requests: int = 0


def run_sandboxed(script_text: str, engine_config, limits: Limits | None = None,
                  mode: Mode = "auto", script_name: str = "script.py",
                  leader: LeaderPath | None = None) -> SandboxResult:
    """Fly ``script_text`` on an engine built from ``engine_config`` (an ``EngineConfig``).

    When the script did not end ``ok`` the show lands every drone still flying (an
    ``auto_land`` event), as ``showlab run`` does; ``recording.meta["script"]`` holds
    ``script_name``, the outcome and the message (:class:`planner.findings.ScriptOutcome`).

    ``mode``: ``auto`` (bubblewrap where the machine allows it, else rlimits, logged),
    ``bubblewrap`` (or :class:`~server.runner.sandbox.SandboxUnavailable`), ``rlimits``, or
    ``none`` (no isolation: trusted scripts and the benchmark's baseline only).
    ``leader``: a drone the host flies along a path itself, which the script may not command
    (:mod:`server.runner.leader`).
    Raises :class:`~server.runner.sandbox.SandboxStartError` if the sandbox failed before the
    script began (a machine problem, not the student's: the worker may retry).
    """
    limits = limits or Limits()
    host = ShowHost(engine_config, leader)
    t0, cpu0 = time.monotonic(), time.thread_time()
    with start(script_text, limits, mode) as sandbox:
        cpu_started = time.thread_time()
        deadline = t0 + limits.wall_s
        watchdog = threading.Timer(limits.wall_s, sandbox.kill)  # breaks a blocked reply write
        watchdog.start()
        try:
            pumped = pump(pidfd=sandbox.pidfd, requests_fd=sandbox.requests_fd,
                          replies_fd=sandbox.replies_fd,
                          stdout_fd=sandbox.process.stdout.fileno(),
                          stderr_fd=sandbox.process.stderr.fileno(),
                          handle=host.handle, deadline=deadline, output_cap=limits.output_bytes)
        finally:
            watchdog.cancel()
        t_script, cpu_served = time.monotonic(), time.thread_time()
        timed_out = pumped.timed_out or t_script >= deadline
    returncode = sandbox.process.returncode
    if pumped.first_request_at is None:  # the bootstrap's hello comes before any student code
        raise SandboxStartError(
            f"the sandbox did not start ({'timed out' if timed_out else f'exit {returncode}'})"
            f": {pumped.stderr.text().strip()[-2000:]}")
    verdict = decide(limits=limits, timed_out=timed_out,
                     returncode=None if timed_out else returncode, ended=host.ended,
                     violation=pumped.violation, time_limit_s=host.engine.config.time_limit_s,
                     time_limit_reached=host.engine.time_limit_reached)
    ok = verdict.outcome is Outcome.OK
    recording = host.finish(land_reason=None if ok else verdict.outcome.value)
    t_end, cpu_end = time.monotonic(), time.thread_time()
    recording.meta["script"] = ScriptOutcome(script_name, verdict.outcome,
                                             None if ok else verdict.message).to_meta()
    startup = (pumped.first_request_at or t_script) - t0
    return SandboxResult(
        recording=recording, outcome=verdict.outcome, message=verdict.message,
        traceback_text=verdict.traceback_text, stdout=pumped.stdout.text(),
        stderr=pumped.stderr.text(), stdout_bytes=pumped.stdout.total,
        stderr_bytes=pumped.stderr.total, returncode=returncode, isolation=sandbox.isolation,
        timings={"startup_s": startup, "script_s": t_script - t0, "finish_s": t_end - t_script,
                 "total_s": t_end - t0, "start_cpu_s": cpu_started - cpu0,
                 "serve_cpu_s": cpu_served - cpu_started, "finish_cpu_s": cpu_end - cpu_served},
        requests=host.requests, refused_requests=host.refused)
