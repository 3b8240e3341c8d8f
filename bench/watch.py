"""Benchmark: what watching a live show through the course server costs its simulator, and
the latency the proxy adds. Prints JSON lines.

* ``watch_sim``: a real Engine of 1000 kinematic drones flying as fast as possible (every drone
  shuttling between two grids 4 m apart, so every step moves every drone), registered in the
  course server's watch registry, stepped for the same show time with 0, 1 and 5 watchers:
  WebSocket clients in another process that read the proxied stream of
  ``/sessions/{id}/view`` through the course server (uvicorn on loopback, in this process, as
  in ``showlab serve``). Sim steps per wall second, and the ratio to 0 watchers measured in the
  same run (runs interleaved 0, 1, 5, 0, 1, 5, ...; the median of the repeats is reported);
  the simulating thread's own CPU time per step (``time.thread_time``), which leaves out
  waiting for the GIL or a core, so its ratio says whether watchers add work to the
  simulation itself. Three settings: the engine on a thread of the server process, as fast as
  possible; the engine in a process of its own forwarding at most 25 frames per wall second
  through a pipe (a frame is four plain arrays); the engine on a thread at wall-clock speed
  (1x, what watchers see), with the real-time factor it kept. ``serving_cpu_cores``: the
  server process's CPU time besides the simulation's (the view, viser, the proxy, uvicorn)
  per wall second, i.e. what the watchers cost the machine.
* ``watch_proxy_latency``: one show flown at wall-clock speed with one client connected to
  the view's viser server directly and one through the proxy, in the same reader process;
  each message's delay is the reader's ``perf_counter()`` at arrival minus viser's
  ``timestampSec`` (its ``perf_counter()`` just before sending; the same monotonic clock in
  both processes). The proxy's added latency is the proxied delay minus the direct one.

The machine has 2 cores shared with other jobs: quote the ratios, not the absolute rates.

    .venv/bin/python bench/watch.py [--quick]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from multiprocessing.connection import Connection
from pathlib import Path

import numpy as np
import rich

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # this checkout's server and tests, not an installed copy

from client_api.protocol import Goto, Phase, Takeoff  # noqa: E402
from planner.limits import Geofence  # noqa: E402
from server.sim.config import EngineConfig  # noqa: E402
from server.sim.engine import Engine  # noqa: E402
from server.sim.recorder import Frame  # noqa: E402
from server.watch.host import LiveHost  # noqa: E402
from server.watch.registry import WatchRegistry  # noqa: E402
from server.watch.show import WatchedShow  # noqa: E402
from tests.watch.course import CourseServer, course_server  # noqa: E402
from tests.watch.wire import decode, watcher  # noqa: E402

N_DRONES = 1000
WATCHERS = (0, 1, 5)
WIDE_FENCE = Geofence(min_xyz=(-1000.0, -1000.0, 0.0), max_xyz=(1000.0, 1000.0, 120.0))
#: Shuttle between two grids this far apart in x, m, at this speed, m/s.
SHUTTLE_M, SHUTTLE_MPS = 4.0, 2.0
#: Frames per wall second a simulator in its own process forwards (the view shows no more).
FORWARD_HZ = 25.0
#: (show seconds per run as fast as possible, per run at 1x, repeats of the 0/1/5 cycle,
#: latency seconds): quick, full
SETTINGS = {"quick": (30.0, 5.0, 1, 5.0), "full": (90.0, 15.0, 3, 20.0)}


# ------------------------------------------------------------------ the reader process
def read_main(urls: list[str], headers: dict[str, str], timed: bool) -> None:
    """The watchers: connect to every URL, say "ready" once each got its first message, read
    until a line on stdin, then print what each received (and, if ``timed``, the delays)."""
    with_first = threading.Barrier(len(urls) + 1)
    stop = threading.Event()
    stats = [{"messages": 0, "bytes": 0, "delays_s": []} for _ in urls]

    def read(i: int, url: str) -> None:
        with watcher(url, headers) as ws:
            ws.recv(timeout=60.0)
            with_first.wait()
            while not stop.is_set():
                try:
                    frame = ws.recv(timeout=0.5)
                except TimeoutError:
                    continue
                arrived = time.perf_counter()
                stats[i]["messages"] += 1
                stats[i]["bytes"] += len(frame)
                if timed:
                    stats[i]["delays_s"].append(arrived - decode(frame)["timestampSec"])

    readers = [threading.Thread(target=read, args=(i, u), daemon=True)
               for i, u in enumerate(urls)]
    for r in readers:
        r.start()
    with_first.wait()
    print("ready", flush=True)
    sys.stdin.readline()
    stop.set()
    for r in readers:
        r.join()
    print(json.dumps(stats), flush=True)


class Readers:
    """A reader process (``read_main``) on ``urls``; :meth:`stop` returns its statistics."""

    def __init__(self, urls: list[str], headers: dict[str, str], timed: bool = False) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, __file__, "--read", json.dumps(urls), json.dumps(headers)]
            + (["--timed"] if timed else []),
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, cwd=ROOT)
        assert self.proc.stdout is not None
        line = self.proc.stdout.readline().strip()
        if line != "ready":
            self.proc.kill()
            raise SystemExit(f"bench/watch.py: the watchers did not connect ({line!r})")

    def stop(self) -> list[dict]:
        out, _ = self.proc.communicate("stop\n", timeout=60)
        return json.loads(out.strip().splitlines()[-1])


# ------------------------------------------------------------------- the simulator
def shuttling_engine(show_s: float, realtime: float | None = None) -> Engine:
    """1000 kinematic drones: take off to 10 m, then shuttle between two grids for longer
    than ``show_s``; every command accepted (else the benchmark stops)."""
    engine = Engine(EngineConfig(n_drones=N_DRONES, seed=1, fidelity="kinematic",
                                 geofence=WIDE_FENCE, time_limit_s=10 * show_s + 60,
                                 realtime_factor=realtime))
    home = engine.home_positions + [0.0, 0.0, 10.0]
    commands: list = [Takeoff(drone=i, altitude_m=10.0) for i in range(N_DRONES)]
    for leg in range(int(show_s / (SHUTTLE_M / SHUTTLE_MPS)) + 4):
        grid = home + [SHUTTLE_M * ((leg + 1) % 2), 0.0, 0.0]
        commands += [Goto(drone=i, x_m=x, y_m=y, z_m=z, speed_mps=SHUTTLE_MPS)
                     for i, (x, y, z) in enumerate(grid.tolist())]
    for command in commands:
        status = engine.submit(command)
        if status.phase is Phase.FAILED:
            raise SystemExit(f"bench/watch.py: {command!r} refused: {status.error}")
    return engine


def register(course: CourseServer, name: str, engine: Engine) -> LiveHost:
    return course.registry.register(WatchedShow.of_engine(
        name, engine, owner_id=course.user_ids["owner"], course_id=course.course_id))


def wait_watched(host: LiveHost, k: int, timeout_s: float = 60.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not (host.watchers == k and (k == 0 or (
            host.view is not None and len(host.view.server.get_clients()) == k))):
        if time.monotonic() > deadline:
            raise SystemExit(f"bench/watch.py: {k} watchers did not attach")
        time.sleep(0.05)


class ThreadShow:
    """The engine stepped on this thread (a session's worker thread in the server process)."""

    def __init__(self, show_s: float, realtime: float | None) -> None:
        self.show_s = show_s
        self.engine = shuttling_engine(show_s, realtime)
        self.subscribe = self.engine.add_frame_listener
        self.unsubscribe = self.engine.remove_frame_listener

    def run(self) -> dict:
        """Fly; steps per wall second and the stepping thread's own CPU time per step
        (``time.thread_time``: waiting for the GIL or a core is not in it, so it is what the
        simulation itself does, frame copies included)."""
        start, cpu = time.perf_counter(), time.thread_time()
        self.engine.advance(self.show_s)
        wall, cpu = time.perf_counter() - start, time.thread_time() - cpu
        return timing(self.engine, self.show_s, wall, cpu)


def timing(engine: Engine, show_s: float, wall: float, cpu: float) -> dict:
    steps = show_s / engine.dt_s
    return {"steps_per_s": steps / wall, "cpu_s": cpu, "cpu_ms_per_step": 1000.0 * cpu / steps,
            "realtime_factor": show_s / wall,
            "drones_moving_at_end": int(np.count_nonzero(
                np.linalg.norm(engine.fleet.vel, axis=1) > 0.1))}


def sim_process_main(conn: Connection, show_s: float, realtime: float | None) -> None:
    """A child process's simulator: it forwards at most ``FORWARD_HZ`` frames per wall second
    to the parent (a frame is four plain arrays), flies on the parent's word, sends its
    timing."""
    engine = shuttling_engine(show_s, realtime)
    due = [0.0]

    def forward(frame: Frame) -> None:
        now = time.monotonic()
        if now >= due[0]:
            due[0] = now + 1.0 / FORWARD_HZ
            conn.send(("frame", frame.t_s, frame.pos, frame.led, frame.state))

    engine.add_frame_listener(forward)
    conn.send(("ready",))
    conn.recv()
    start, cpu = time.perf_counter(), time.thread_time()
    engine.advance(show_s)
    wall, cpu = time.perf_counter() - start, time.thread_time() - cpu
    conn.send(("done", timing(engine, show_s, wall, cpu)))


class ProcessShow:
    """The engine in a process of its own; a thread here hands its frames to the listeners
    the registry subscribed."""

    def __init__(self, show_s: float, realtime: float | None) -> None:
        ctx = multiprocessing.get_context("spawn")
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=sim_process_main, args=(child, show_s, realtime),
                                daemon=True)
        self.proc.start()
        assert self.conn.recv() == ("ready",)
        self.listeners: tuple = ()
        self.result: dict = {}

    def subscribe(self, fn) -> None:  # noqa: ANN001
        self.listeners = (*self.listeners, fn)

    def unsubscribe(self, fn) -> None:  # noqa: ANN001
        self.listeners = tuple(f for f in self.listeners if f != fn)

    def run(self) -> dict:
        self.conn.send("go")
        while True:
            message = self.conn.recv()
            if message[0] == "done":
                self.proc.join(timeout=60)
                return message[1]
            frame = Frame(*message[1:])
            for fn in self.listeners:
                fn(frame)


def sim_run(course: CourseServer, k: int, show_s: float, tag: str, realtime: float | None,
            where: str) -> dict:
    """One fresh engine (on this thread, or in its own process) flying ``show_s`` with ``k``
    watchers."""
    show = ThreadShow(show_s, realtime) if where == "thread" else ProcessShow(show_s, realtime)
    host = course.registry.register(WatchedShow(
        tag, course.user_ids["owner"], course.course_id, N_DRONES, show.subscribe,
        show.unsubscribe, geofence=WIDE_FENCE))
    url = f"{course.ws_url}/sessions/{tag}/view"
    readers = Readers([url] * k, course.cookie("owner")) if k else None
    wait_watched(host, k)
    cpu, wall = time.process_time(), time.perf_counter()
    result = show.run()
    cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    # The server process's CPU besides the simulation: the view, viser, the proxy, uvicorn.
    result["serving_cores"] = (cpu - (result["cpu_s"] if where == "thread" else 0.0)) / wall
    received = readers.stop() if readers else []
    course.registry.unregister(tag)
    result["mb_per_watcher"] = [round(r["bytes"] / 1e6, 2) for r in received]
    return result


def sim_lines(course: CourseServer, show_s: float, repeats: int,
              realtime: float | None = None, where: str = "thread") -> list[dict]:
    """One line per watcher count: medians over ``repeats`` interleaved runs, ratios to the
    runs with no watcher."""
    runs: dict[int, list[dict]] = {k: [] for k in WATCHERS}
    pace = "fast" if realtime is None else "paced"
    for rep in range(repeats):
        for k in WATCHERS:
            runs[k].append(sim_run(course, k, show_s, f"sim-{where}-{pace}-{k}-{rep}",
                                   realtime, where))

    def median(k: int, key: str) -> float:
        return statistics.median(r[key] for r in runs[k])

    lines = []
    for k in WATCHERS:
        line = {"bench": "watch_sim", "drones": N_DRONES, "fidelity": "kinematic",
                "sim_in": "a thread of the server process" if where == "thread"
                else "a process of its own",
                "pace": "as fast as possible" if realtime is None else f"{realtime:g}x",
                "watchers": k, "sim_s": show_s, "steps_per_s": round(median(k, "steps_per_s"), 1),
                "ratio_to_0_watchers": round(median(k, "steps_per_s") / median(0, "steps_per_s"),
                                             3),
                "sim_cpu_ms_per_step": round(median(k, "cpu_ms_per_step"), 4),
                "sim_cpu_ratio_to_0_watchers": round(
                    median(k, "cpu_ms_per_step") / median(0, "cpu_ms_per_step"), 3),
                "serving_cpu_cores": round(median(k, "serving_cores"), 3),
                "runs_steps_per_s": [round(r["steps_per_s"], 1) for r in runs[k]],
                "drones_moving_at_end": runs[k][-1]["drones_moving_at_end"],
                "mb_per_watcher": runs[k][-1]["mb_per_watcher"]}
        if realtime is not None:
            line["realtime_factor"] = round(median(k, "realtime_factor"), 3)
        lines.append(line)
    return lines


def latency_line(course: CourseServer, seconds: float) -> dict:
    """Direct and proxied delays of the same view's messages during a wall-clock flight."""
    engine = shuttling_engine(seconds, realtime=1.0)
    host = register(course, "latency", engine)
    port = host.attach()  # the view is up, so the direct client has a server to reach
    readers = Readers([f"ws://127.0.0.1:{port}", f"{course.ws_url}/sessions/latency/view"],
                      course.cookie("owner"), timed=True)
    engine.advance(seconds)
    direct, proxied = readers.stop()
    host.detach()
    course.registry.unregister("latency")

    def ms(delays: list[float], q: float) -> float:
        return round(1000.0 * float(np.quantile(delays, q)), 3)

    d, p = direct["delays_s"], proxied["delays_s"]
    return {"bench": "watch_proxy_latency", "drones": N_DRONES, "seconds": seconds,
            "messages_direct": len(d), "messages_proxied": len(p),
            "direct_ms_p50": ms(d, 0.5), "proxied_ms_p50": ms(p, 0.5),
            "added_ms_p50": round(ms(p, 0.5) - ms(d, 0.5), 3),
            "direct_ms_p95": ms(d, 0.95), "proxied_ms_p95": ms(p, 0.95),
            "added_ms_p95": round(ms(p, 0.95) - ms(d, 0.95), 3),
            "kb_per_message": round(proxied["bytes"] / max(len(p), 1) / 1e3, 1)}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="one short cycle (about a minute)")
    parser.add_argument("--read", nargs=2, metavar=("URLS", "HEADERS"), help=argparse.SUPPRESS)
    parser.add_argument("--timed", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.read:
        read_main(json.loads(args.read[0]), json.loads(args.read[1]), args.timed)
        return
    fast_s, paced_s, repeats, latency_s = SETTINGS["quick" if args.quick else "full"]
    # viser's thread may print "Server stopped" after stop() has returned (its join times out
    # on a loaded machine) and so past server.viewer.servers' mute; stdout is JSON lines only.
    rich.get_console().quiet = True
    with tempfile.TemporaryDirectory() as tmp, \
            course_server(Path(tmp) / "data", WatchRegistry(idle_stop_s=0.5)) as course:
        for where in ("thread", "process"):
            for line in sim_lines(course, fast_s, repeats, where=where):
                print(json.dumps(line), flush=True)
        for line in sim_lines(course, paced_s, repeats, realtime=1.0):
            print(json.dumps(line), flush=True)
        print(json.dumps(latency_line(course, latency_s)), flush=True)


if __name__ == "__main__":
    main()
