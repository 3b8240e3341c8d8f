"""Benchmark: what a live session's layers cost under load, against a bare socket, in the same run.

``bench/live.py`` measures the whole path (the course server, the handoff, the worker
processes) against embedded flights; this one holds the simulator side still and swaps the
wire, to see what the WebSocket layers cost when 60 processes share 2 cores. Each of
``--sessions`` client processes (default 30) flies ``bench/live.py``'s ``FLIGHT`` (20 drones,
dynamic fidelity, as fast as possible) against a ``ShowHost`` of its own, all started
together once every one has its show open, over loopback TCP in one of three ways:

* ``bare``: the baseline. A 4-byte length prefix and the request's JSON, a forked process per
  session serving ``ShowHost.handle`` with blocking ``recv``.
* ``websocket``: the live session's own classes over the same socket (the handshake left out):
  the client's :class:`~client_api.transports.websocket.WebSocket` exchange and the worker's
  :class:`~server.sessions.conversation.Conversation` with its :class:`Flight` (``converse``:
  ``poll``, the frame checks, the count and the rate bucket), a forked process per session.
* ``threads``: ``bare``'s wire, with every session a thread in one of ``--processes`` (2)
  forked processes: what serving several sessions in one worker would gain.

Each mode's line has the span from the first flight's start to the last one's end and the
clients' CPU per request; the last line has each mode's span over ``bare``'s (medians of
``--rounds`` rounds, the modes interleaved in each).

    .venv/bin/python bench/live_layers.py [--sessions 30] [--rounds 2] [--processes 2]
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import socket
import statistics
import subprocess
import sys
import threading
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # this checkout's server and client, not an installed copy

from live import FLIGHT  # noqa: E402
from live_layers_client import read_message, write_message  # noqa: E402

import server.sessions.warm  # noqa: E402, F401 - the kernels loaded once, before the forks
from client_api.protocol import Reply  # noqa: E402
from server.runner.host import ShowHost  # noqa: E402
from server.sessions.conversation import Conversation, Rules, converse  # noqa: E402
from server.sessions.flight import Flight, FlightPlan  # noqa: E402
from server.sessions.limits import MessageRate  # noqa: E402
from server.sim.config import EngineConfig  # noqa: E402

MODES = ("bare", "websocket", "threads")
#: The client process (it loads no simulator).
CLIENT = Path(__file__).with_name("live_layers_client.py")
CONFIG = EngineConfig(n_drones=20, seed=1, fidelity="dynamic")
def serve_bare(sock: socket.socket) -> None:
    """One session on the bare wire until the client goes."""
    host = ShowHost(CONFIG)
    try:
        while True:
            write_message(sock, host.handle(read_message(sock)))
    except EOFError:
        pass


def serve_websocket(sock: socket.socket) -> None:
    """One session as a live session's worker serves it (no server: nobody watches)."""
    talk: Conversation | None = None

    def on_frame(*_) -> None:
        if talk is not None:
            talk.check()

    flight = Flight(FlightPlan(CONFIG, "flight.py", keep=False, folder=Path(os.devnull)),
                    on_frame)
    show = flight.show()
    gc.freeze()
    pipe, _ = os.pipe()  # the server's pipe: never written here
    sock.setblocking(False)
    talk = Conversation(sock, b"", Rules(idle_timeout_s=600.0), pipe, lambda: None)
    talk.send(Reply(time_s=0.0, show=show).model_dump_json().encode())
    end = converse(talk, flight, MessageRate(1e9), lambda: None)
    if end.reply is not None:
        talk.send(end.reply)


def accept_into(listener: socket.socket, serve) -> None:
    sock, _ = listener.accept()
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, True)
    serve(sock)
    sock.close()


def start_servers(listener: socket.socket, mode: str, sessions: int, processes: int
                  ) -> list[int]:
    """Forked server processes for ``sessions`` connections; their PIDs."""
    if mode == "threads":
        groups = [sessions // processes + (i < sessions % processes) for i in range(processes)]
    else:
        groups = [1] * sessions
    serve = serve_websocket if mode == "websocket" else serve_bare
    pids = []
    for count in groups:
        pid = os.fork()
        if pid == 0:  # the child serves its connections, then exits without cleanup
            threads = [threading.Thread(target=accept_into, args=(listener, serve))
                       for _ in range(count)]
            for thread in threads:
                thread.start()
            for thread in threads:
                thread.join()
            os._exit(0)
        pids.append(pid)
    return pids


def fly(mode: str, sessions: int, processes: int) -> dict:
    listener = socket.create_server(("127.0.0.1", 0), backlog=sessions)
    port = listener.getsockname()[1]
    pids = start_servers(listener, mode, sessions, processes)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    clients = [subprocess.Popen([sys.executable, str(CLIENT), str(port), mode, FLIGHT], env=env,
                                stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
               for _ in range(sessions)]
    try:
        for client in clients:
            assert client.stdout is not None and client.stdout.readline().strip() == "ready"
        for client in clients:
            assert client.stdin is not None
            client.stdin.write("go\n")
            client.stdin.flush()
        flights = [json.loads(client.communicate(timeout=1800)[0].splitlines()[-1])
                   for client in clients]
    finally:
        for client in clients:
            if client.poll() is None:
                client.kill()
                client.wait()
        for pid in pids:
            os.waitpid(pid, 0)
        listener.close()
    requests = sum(f["requests"] for f in flights)
    return {"bench": "live_layers", "mode": mode, "sessions": sessions,
            "span_s": round(max(f["end"] for f in flights) - min(f["start"] for f in flights), 3),
            "client_cpu_us_per_request": round(1e6 * sum(f["cpu_s"] for f in flights)
                                               / requests, 1)}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sessions", type=int, default=30)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--processes", type=int, default=2, help="of the threads mode (2)")
    args = parser.parse_args(argv)
    spans: dict[str, list[float]] = {mode: [] for mode in MODES}
    for round_ in range(1, args.rounds + 1):
        for mode in MODES:
            line = fly(mode, args.sessions, args.processes)
            spans[mode].append(line["span_s"])
            print(json.dumps({**line, "round": round_}), flush=True)
    bare = statistics.median(spans["bare"])
    print(json.dumps({"bench": "live_layers", "mode": "ratio", "rounds": args.rounds,
                      **{f"{mode}_over_bare": round(statistics.median(spans[mode]) / bare, 2)
                         for mode in MODES[1:]}}), flush=True)


if __name__ == "__main__":
    main()
