"""Benchmark: what a request's process crossings cost by themselves on this machine.

A live request crosses four process boundaries (script → server over TCP, server → session
worker over a socketpair, and back). This measures those crossings with nothing else: a
200-byte message bounced through the same four boundaries (``relayed``: a client process, a
relay process, an echo process) and, as the baseline in the same run, through two
(``direct``: the client and the echo process over TCP). CPU per round trip is every process's
user + system time over the round trips (``getrusage``); wall per round trip too. Modes
alternate, each in fresh processes, ``--repeats`` times.

    .venv/bin/python bench/crossings.py [--round-trips 5000] [--repeats 2]

Prints one JSON line per run, then a ratio line (medians: relayed over direct). docs/live.md
compares it with a live request's CPU (the rest is each hop's Python work).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import socket
import statistics
import time

MESSAGE = b"x" * 200
BUFFER = 65536


def _cpu_s(who: int) -> float:
    usage = resource.getrusage(who)
    return usage.ru_utime + usage.ru_stime


def _echo(sock: socket.socket) -> None:
    while data := sock.recv(BUFFER):
        sock.sendall(data)


def _relay(client: socket.socket, worker: socket.socket) -> None:
    while data := client.recv(BUFFER):
        worker.sendall(data)
        client.sendall(worker.recv(BUFFER))


def _accepted(listener: socket.socket) -> socket.socket:
    conn, _ = listener.accept()
    conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, True)
    return conn


def _fork(serve) -> int:
    """Run ``serve()`` in a child process that exits when it returns; the child's pid."""
    pid = os.fork()
    if pid == 0:
        try:
            serve()
        finally:
            os._exit(0)
    return pid


def run_once(mode: str, round_trips: int) -> dict:
    """Bounce ``round_trips`` messages ``direct`` (2 crossings) or ``relayed`` (4)."""
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(1)
    children_before = _cpu_s(resource.RUSAGE_CHILDREN)
    if mode == "relayed":
        near, far = socket.socketpair()
        pids = [_fork(lambda: (near.close(), _echo(far))),
                _fork(lambda: (far.close(), _relay(_accepted(listener), near)))]
        near.close()
        far.close()
    else:
        pids = [_fork(lambda: _echo(_accepted(listener)))]
    client = socket.create_connection(listener.getsockname())
    client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, True)
    own_before, start = _cpu_s(resource.RUSAGE_SELF), time.perf_counter()
    for _ in range(round_trips):
        client.sendall(MESSAGE)
        client.recv(BUFFER)
    wall_s, own_s = time.perf_counter() - start, _cpu_s(resource.RUSAGE_SELF) - own_before
    client.close()
    listener.close()
    for pid in pids:
        os.waitpid(pid, 0)
    others_s = _cpu_s(resource.RUSAGE_CHILDREN) - children_before
    per = 1e6 / round_trips
    return {"bench": "crossings", "mode": mode, "crossings": 4 if mode == "relayed" else 2,
            "round_trips": round_trips, "wall_us_per_round_trip": round(per * wall_s, 1),
            "cpu_us_per_round_trip": round(per * (own_s + others_s), 1)}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--round-trips", type=int, default=5000)
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args(argv)
    if args.round_trips < 1 or args.repeats < 1:
        parser.error("--round-trips and --repeats must be at least 1")
    lines = []
    for _ in range(args.repeats):
        for mode in ("direct", "relayed"):
            lines.append(run_once(mode, args.round_trips))
            print(json.dumps(lines[-1]), flush=True)

    def median(mode: str, key: str) -> float:
        return statistics.median(x[key] for x in lines if x["mode"] == mode)

    print(json.dumps({
        "bench": "crossings", "mode": "ratio",
        "relayed_cpu_us": median("relayed", "cpu_us_per_round_trip"),
        "direct_cpu_us": median("direct", "cpu_us_per_round_trip"),
        "cpu_relayed_over_direct": round(median("relayed", "cpu_us_per_round_trip")
                                         / median("direct", "cpu_us_per_round_trip"), 2),
        "load_1min": round(os.getloadavg()[0], 2)}), flush=True)


if __name__ == "__main__":
    main()
