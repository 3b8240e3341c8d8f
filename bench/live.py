"""Benchmark: many live sessions flown at once from client processes over loopback, against
the same flights on the embedded simulator, in the same run.

``python -m server.cli serve`` starts on a free loopback port (a temporary data folder, demo
data, the live limits raised to fit the load); ``--sessions`` client processes (default 30)
each fly ``FLIGHT`` with ``--drones`` drones (default 20) as fast as possible
(``SHOWLAB_SPEED=0``) on a session of their own, all started together; once every one has
its show open, they fly together. Then the same processes fly the same flight embedded
(``SHOWLAB_SERVER`` unset), together again once every one has built its engine. Each process
times its own flight (from its first call to the show's end) and, on the network, every
request's round trip. (The start barrier keeps the processes' starts out of the flights'
span: importing the simulator costs an embedded process about as much CPU as its flight, and
without the barrier the first flights shared the machine with the last processes' imports,
which made the embedded span 1.5x longer than its flights and the ratio look ~1.7x better.)

This repeats ``--rounds`` times (default 3), network then embedded each time, on the same
server: the machine's speed drifts over minutes (the same embedded half took 5.4-9.9 s in
runs minutes apart), so each round's ratio compares two halves seconds apart and the run
reports their median.

Figures:

* ``round_trip``: per-command round trip (a ``submit``: the command to the ground station and
  its acknowledgement, which advances no show time, so all of it is beyond the simulated TDMA
  delay), p50 and p99 in ms over every session; and the same over every request (those that
  step the show include the simulation's compute). Goal: command p99 under 50 ms.
* ``throughput``: aggregate simulated drone-seconds per wall second (the sum over sessions of
  drones x show duration, over the span from the first flight's start to the last one's end),
  network and embedded, and their ratio (each round's, and their median). Goal: the network
  within 2x of embedded.

Prints JSON lines (one per mode and round, then the comparison: the p99 over every round's
commands, the median ratios); the last line has the machine's 1-minute load average before
and after: on a shared machine other work slows both modes. The server is
stopped by its PID in every case.

    .venv/bin/python bench/live.py [--sessions 30] [--drones 20] [--fidelity dynamic] [--rounds 3]
    .venv/bin/python bench/live.py --quick      # 4 sessions of 5 drones, one round
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # this checkout's server and tests, not an installed copy

from grading import demo_logins, login, percentile  # noqa: E402

from tests.server.live import LiveServer  # noqa: E402

GOAL_P99_MS = 50.0
GOAL_RATIO = 2.0

#: The flight each process makes: parallel moves, polled handles, telemetry reads, LEDs.
FLIGHT = """
from client_api import current_show, parallel

show = current_show()
drones = [show.connect(i) for i in range(show.n_drones)]
with parallel():
    for d in drones:
        d.takeoff(2.0 + (d.id % 3))
for leg in range(3):
    for d in drones:
        d.set_led(80 * leg, 255 - 80 * leg, d.id % 256)
    handles = [d.goto(2.5 * (d.id % 5) + 3.0 * (leg % 2), 2.5 * (d.id // 5), 2.0 + (d.id % 3),
                      speed=3.0, wait=False) for d in drones]
    while not all(h.done() for h in handles):
        drones[0].get_position()
with parallel():
    for d in drones:
        d.land()
"""

#: Wraps FLIGHT: times the flight (and, on a course server, each request), prints one JSON line
#: with the process's CPU seconds over the flight (``cpu_s``) and, on a course server, the CPU
#: spent moving requests' bytes (``wire_cpu_s``: the WebSocket send and receive) and in the
#: whole request calls (``call_cpu_s``: the wire plus encoding the request, decoding the reply).
RUNNER = """
import json, sys, time
from collections import defaultdict
from client_api import current_show

show = current_show()
transport = show.transport
rtt = defaultdict(list)
timed_bodies = []
cpu = {"wire_cpu_s": 0.0, "call_cpu_s": 0.0}
if hasattr(transport, "_exchange"):
    exchange, call = transport._exchange, transport._call

    def timed(body):
        t0, c0 = time.perf_counter(), time.process_time()
        answer = exchange(body)
        t1, c1 = time.perf_counter(), time.process_time()
        timed_bodies.append((body, t1 - t0))  # sorted by kind after the flight
        cpu["wire_cpu_s"] += c1 - c0
        return answer

    def counted(request):
        c0 = time.process_time()
        try:
            return call(request)
        finally:
            cpu["call_cpu_s"] += time.process_time() - c0

    transport._exchange, transport._call = timed, counted
print("ready", flush=True)  # the show is open: wait until every process's is
sys.stdin.readline()
start, cpu0 = time.time(), time.process_time()
exec(compile(open(sys.argv[1]).read(), sys.argv[1], "exec"), {"__name__": "__main__"})
show.finish()
end = time.time()
for body, seconds in timed_bodies:
    rtt[json.loads(body)["type"]].append(seconds)
print(json.dumps({"start": start, "end": end, "show_s": show.time_s, "n": show.n_drones,
                  "rtt": rtt, "cpu_s": time.process_time() - cpu0, **cpu}))
"""


def fly_all(folder: Path, env: dict[str, str], sessions: int) -> list[dict]:
    """Start ``sessions`` runner processes at once, let them fly together once every one has
    its show open (so no flight shares the machine with another process's start: importing
    the simulator, opening a session); their JSON lines."""
    flight, runner = folder / "flight.py", folder / "runner.py"
    flight.write_text(FLIGHT)
    runner.write_text(RUNNER)
    procs = [subprocess.Popen([sys.executable, str(runner), str(flight)], env=env, cwd=folder,
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True)
             for _ in range(sessions)]
    try:
        for proc in procs:
            assert proc.stdout is not None
            if proc.stdout.readline().strip() != "ready":
                _, err = proc.communicate(timeout=60)
                raise SystemExit(f"bench/live.py: a flight failed:\n{err}")
        lines = []
        for proc in procs:  # go
            assert proc.stdin is not None
            proc.stdin.write("go\n")
            proc.stdin.flush()
        for proc in procs:
            out, err = proc.communicate(timeout=1800)
            if proc.returncode != 0:
                raise SystemExit(f"bench/live.py: a flight failed:\n{err}")
            lines.append(json.loads(out.strip().splitlines()[-1]))
        return lines
    finally:
        for proc in procs:
            if proc.poll() is None:
                proc.kill()
                proc.wait()


def process_cpu_s(pid: int) -> tuple[float, float]:
    """(own, reaped children's) CPU seconds of process ``pid`` (user + system, from
    ``/proc/<pid>/stat``)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    utime, stime, cutime, cstime = (int(x) for x in fields[11:15])
    tick = os.sysconf("SC_CLK_TCK")
    return (utime + stime) / tick, (cutime + cstime) / tick


def children(pid: int) -> list[int]:
    """The child processes of ``pid``."""
    found = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        found += [int(x) for x in (task / "children").read_text().split()]
    return found


def forkserver(pid: int) -> int:
    """The server's forkserver (the parent of every session's worker process)."""
    for child in children(pid):
        if b"forkserver" in Path(f"/proc/{child}/cmdline").read_bytes():
            return child
    raise SystemExit("bench/live.py: the server started no forkserver (no live session ran)")


def server_cpu(pid: int) -> dict[str, float]:
    """CPU seconds so far of the server process and of the session worker processes it ran
    (reaped by its forkserver, so building each session's engine counts: the embedded
    flights build theirs before they start timing), once every session has ended."""
    fork = forkserver(pid)
    deadline = time.monotonic() + 30.0
    while children(fork) and time.monotonic() < deadline:  # sessions still closing
        time.sleep(0.1)
    own, _ = process_cpu_s(pid)
    _, workers = process_cpu_s(fork)  # its own CPU is its preloading, before any session
    return {"server_cpu_s": own, "workers_cpu_s": workers}


def cpu_split(flights: list[dict], requests: int, server: dict[str, float] | None
              ) -> dict[str, float]:
    """CPU per request, microseconds: the client processes' (and, on the network, the part in
    request calls, and of that the WebSocket's), the server process's, the workers'."""
    per = 1e6 / requests
    split = {"cpu_us_per_request_client": round(per * sum(f["cpu_s"] for f in flights), 1)}
    if server is not None:
        split.update({
            "cpu_us_per_request_client_calls": round(
                per * sum(f["call_cpu_s"] for f in flights), 1),
            "cpu_us_per_request_client_websocket": round(
                per * sum(f["wire_cpu_s"] for f in flights), 1),
            "cpu_us_per_request_server": round(per * server["server_cpu_s"], 1),
            "cpu_us_per_request_workers": round(per * server["workers_cpu_s"], 1)})
        split["cpu_us_per_request_total"] = round(
            split["cpu_us_per_request_client"] + split["cpu_us_per_request_server"]
            + split["cpu_us_per_request_workers"], 1)
    else:
        split["cpu_us_per_request_total"] = split["cpu_us_per_request_client"]
    return split


def mode_line(mode: str, flights: list[dict]) -> dict:
    span = max(f["end"] for f in flights) - min(f["start"] for f in flights)
    drone_s = sum(f["n"] * f["show_s"] for f in flights)
    line = {"bench": "live", "mode": mode, "sessions": len(flights),
            "drones": flights[0]["n"], "show_s": round(flights[0]["show_s"], 3),
            "wall_s": round(span, 3), "drone_s_per_wall_s": round(drone_s / span, 1)}
    if mode == "network":
        submits = [x for f in flights for x in f["rtt"].get("submit", [])]
        every = [x for f in flights for values in f["rtt"].values() for x in values]
        line.update({
            "command_rtt_ms_p50": round(1e3 * percentile(submits, 50), 2),
            "command_rtt_ms_p99": round(1e3 * percentile(submits, 99), 2),
            "request_rtt_ms_p50": round(1e3 * percentile(every, 50), 2),
            "request_rtt_ms_p99": round(1e3 * percentile(every, 99), 2),
            "commands": len(submits), "requests": len(every)})
    return line


def run(sessions: int, drones: int, fidelity: str, rounds: int = 1) -> list[dict]:
    """``rounds`` times the network flights then the embedded ones: a line per mode and
    round, then the comparison (the median of the rounds' ratios: the machine's speed drifts
    over minutes, and each round compares two halves a few seconds apart)."""
    load_before = os.getloadavg()[0]
    base = {k: v for k, v in os.environ.items() if not k.startswith("SHOWLAB_")}
    show = {"SHOWLAB_DRONES": str(drones), "SHOWLAB_FIDELITY": fidelity, "SHOWLAB_SEED": "1",
            "PYTHONPATH": str(ROOT)}
    limits = {"SHOWLAB_LIVE_MAX_SESSIONS": str(sessions + 1),
              "SHOWLAB_LIVE_MAX_SESSIONS_PER_USER": str(sessions + 1),
              "SHOWLAB_LIVE_MAX_DRONES": str(sessions * drones + 1),
              "SHOWLAB_LIVE_MAX_DRONES_PER_USER": str(sessions * drones + 1),
              "SHOWLAB_LIVE_MAX_MESSAGES_PER_S": "1000000", "SHOWLAB_DEMO": "1"}
    lines, ratios, cpus, submits = [], [], [], []
    with tempfile.TemporaryDirectory(prefix="showlab-bench-live-") as tmp:
        folder = Path(tmp)
        server = LiveServer(folder / "data", **limits)
        server.start(timeout_s=300.0)  # a loaded machine starts it slowly
        try:
            demo = demo_logins(server.output)
            student = next(u for u, (role, _) in demo.items() if role == "student")
            client = login(server, student, demo[student][1])
            token = client.post("/tokens", json={"name": "bench"}).json()["secret"]
            client.close()
            assert server.proc is not None
            remote = {**base, **show, "SHOWLAB_SERVER": server.url, "SHOWLAB_TOKEN": token,
                      "SHOWLAB_SPEED": "0"}
            before = {"server_cpu_s": process_cpu_s(server.proc.pid)[0], "workers_cpu_s": 0.0}
            for round_ in range(1, rounds + 1):
                network = fly_all(folder, remote, sessions)
                after = server_cpu(server.proc.pid)
                on_server = {k: after[k] - before[k] for k in after}
                before = after
                embedded = fly_all(folder, {**base, **show}, sessions)
                net, emb = mode_line("network", network), mode_line("embedded", embedded)
                # both per network request (embedded makes no requests): their ratio is the
                # CPU ratio of the same flights
                net.update(cpu_split(network, net["requests"], on_server), round=round_)
                emb.update(cpu_split(embedded, net["requests"], None), round=round_)
                lines += [net, emb]
                ratios.append(emb["drone_s_per_wall_s"] / net["drone_s_per_wall_s"])
                cpus.append(net["cpu_us_per_request_total"] / emb["cpu_us_per_request_total"])
                submits += [x for f in network for x in f["rtt"].get("submit", [])]
        finally:
            server.stop()
    ratio, p99 = statistics.median(ratios), round(1e3 * percentile(submits, 99), 2)
    lines.append({"bench": "live", "mode": "ratio", "rounds": rounds,
                  "embedded_over_network": round(ratio, 2),
                  "embedded_over_network_rounds": [round(r, 2) for r in ratios],
                  "goal_ratio": GOAL_RATIO, "ratio_ok": ratio <= GOAL_RATIO,
                  "command_rtt_ms_p99": p99, "goal_p99_ms": GOAL_P99_MS,
                  "p99_ok": p99 < GOAL_P99_MS,
                  "cpu_over_embedded": round(statistics.median(cpus), 2),
                  "load_1min_before": round(load_before, 2),
                  "load_1min_after": round(os.getloadavg()[0], 2), "cpus": os.cpu_count()})
    return lines


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sessions", type=int, default=30, help="client processes (30)")
    parser.add_argument("--drones", type=int, default=20, help="drones per session (20)")
    parser.add_argument("--fidelity", default="dynamic", choices=("dynamic", "kinematic"))
    parser.add_argument("--rounds", type=int, default=3,
                        help="network-then-embedded rounds; the ratio is their median (3)")
    parser.add_argument("--quick", action="store_true", help="4 sessions of 5 drones, 1 round")
    args = parser.parse_args(argv)
    if args.quick:
        args.sessions, args.drones, args.rounds = 4, 5, 1
    if min(args.sessions, args.drones, args.rounds) < 1:
        parser.error("--sessions, --drones and --rounds must be at least 1")
    for line in run(args.sessions, args.drones, args.fidelity, args.rounds):
        print(json.dumps(line), flush=True)


if __name__ == "__main__":
    main()
