"""Benchmark: a class's burst of submissions graded by the real course server.

Two measurements in one run, on the same machine load:

* ``sandbox``: the assignment's reference solution (``assignments/grid_to_ring/solution.py``,
  16 drones, dynamic fidelity, the ``calm`` scenario's engine config) through
  ``server.runner.run_sandboxed`` in ``bubblewrap`` and in ``none`` mode, interleaved
  (``bench/sandbox.py``'s ``workload``): the sandbox's cost per run in seconds, the
  start-up part of it, and the ratio to the unsandboxed baseline. Goal: under 0.3 s a run.
  Then the same scenario graded in this process (``grade_scenario``): the sandboxed run
  next to the scoring that follows it, the one-run cost a grading worker pays; and the
  ``cpu`` line: that run's CPU seconds by phase (docs/runner.md, "Cost of one graded run").
* ``burst``: ``python -m server.cli serve`` on a free loopback port (a temporary data folder,
  the embedded SQLite default, demo data on, ``--workers`` grading threads), the demo
  students plus extra students from a Canvas roster (``showlab admin import-roster``) to make
  ``--submissions`` distinct students, each logged in, then every student submits the
  solution back to back. The instructor polls until every run finished (a few submissions a
  sweep, so polling does not steal the graders' CPU), then reads each run's server-side
  timestamps. Submit-to-result is a submission's ``submitted_at`` to its last run's
  ``finished_at``; ``graded_s`` is the first submission to the last result; throughput is
  runs (one per scenario: two a submission) per minute over that span.
  Goal: a 100-student class graded within 3 minutes with 2 workers. The line ends with the
  machine's 1-minute load average: on a shared machine, other work slows the graders.

Prints JSON lines: the sandbox lines (per mode, medians over ``--repeats``; then the ratio),
the ``grade_scenario`` line, the ``cpu`` line, then one ``burst`` line. A run that is not
graded ``done`` stops the benchmark with its reason instead of printing a figure. The server
is stopped (SIGTERM to its PID) in every case.

    .venv/bin/python bench/grading.py [--submissions 100] [--workers 2] [--repeats 5]
    .venv/bin/python bench/grading.py --quick      # 4 submissions, 1 repeat
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from datetime import datetime
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # this checkout's server and tests, not an installed copy

from sandbox import workload  # noqa: E402

from server.grading.grade import ScenarioRun, grade_scenario, score_flight  # noqa: E402
from server.grading.loader import LoadedAssignment, load_assignment  # noqa: E402
from server.grading.queue import write_artefacts  # noqa: E402
from server.runner.run import run_sandboxed  # noqa: E402
from server.runner.sandbox import Limits  # noqa: E402
from tests.server.live import LiveServer  # noqa: E402

SLUG = "grid_to_ring"
#: Students added by the roster import get these usernames (``bench-001`` ...).
EXTRA_PREFIX = "bench-"
#: Submissions looked at per polling sweep (the oldest unfinished ones: the queue is FIFO).
POLL_BATCH = 5
POLL_PERIOD_S = 0.5
GOAL_OVERHEAD_S = 0.3
#: A 100-student class graded within 3 minutes: scaled to the burst's size.
GOAL_CLASS_S = 180.0
GOAL_CLASS_SIZE = 100


def percentile(values: list[float], q: float) -> float:
    """The ``q``-th percentile (0..100) by the nearest-rank rule: an observed value, so the
    p99 of 100 latencies is the second slowest, of 10 the slowest."""
    ordered = sorted(values)
    rank = max(1, math.ceil(q / 100 * len(ordered)))
    return ordered[rank - 1]


def demo_logins(output: str) -> dict[str, tuple[str, str]]:
    """username -> (course role, password) from the logins ``showlab serve`` prints once at
    a first start (``server.accounts.demo.format_logins``)."""
    lines = output.split("Showlab demo data created.", 1)[-1].splitlines()[1:]
    logins = {}
    for line in lines:
        if not line.startswith("  "):
            break
        role, username, password = line.split()
        logins[username] = (role, password)
    if not logins:
        raise SystemExit(f"bench/grading.py: the server printed no demo logins:\n{output}")
    return logins


def roster_csv(n: int) -> str:
    """A Canvas gradebook export with ``n`` students ``bench-001`` ... (docs/server.md)."""
    buf = io.StringIO()
    writer = csv.writer(buf, quoting=csv.QUOTE_ALL)
    writer.writerow(["Student", "ID", "SIS User ID", "SIS Login ID", "Section"])
    for i in range(1, n + 1):
        writer.writerow([f"Student, Bench {i}", str(9000 + i), f"B{i}", f"{EXTRA_PREFIX}{i:03d}",
                         "Bench"])
    return buf.getvalue()


def add_students(server: LiveServer, n: int, folder: Path) -> dict[str, str]:
    """Enrol ``n`` new students in the demo course with ``showlab admin import-roster`` (on
    the running server's database); username -> initial password."""
    if n <= 0:
        return {}
    roster, creds = folder / "roster.csv", folder / "credentials.csv"
    roster.write_text(roster_csv(n))
    done = subprocess.run(
        [sys.executable, "-m", "server.cli", "admin", "import-roster", "demo", str(roster),
         "--credentials", str(creds)], cwd=ROOT, env=server.env, capture_output=True,
        text=True, timeout=300)
    if done.returncode != 0:
        raise SystemExit(f"bench/grading.py: the roster import failed:\n{done.stderr}")
    return {row["username"]: row["password"] for row in csv.DictReader(creds.open())}


def login(server: LiveServer, username: str, password: str) -> httpx.Client:
    """A cookie session of ``username`` that sends its CSRF token on every request."""
    client = server.client()
    answer = client.post("/auth/login", json={"username": username, "password": password})
    if answer.status_code != 200:
        client.close()
        raise SystemExit(f"bench/grading.py: {username} could not log in: {answer.text}")
    client.headers["X-CSRF-Token"] = answer.json()["csrf_token"]
    return client


def assignment_id(staff: httpx.Client) -> int:
    """The demo course's id of the grid_to_ring assignment."""
    course = next(c for c in staff.get("/courses").json()["items"] if c["code"] == "demo")
    items = staff.get(f"/courses/{course['id']}/assignments").json()["items"]
    return next(a["id"] for a in items if a["slug"] == SLUG)


def submit_all(students: list[httpx.Client], aid: int, script: str) -> tuple[list[int],
                                                                             list[float]]:
    """Every student submits once, back to back: the submission ids and each upload's
    request time in seconds."""
    ids, upload_s = [], []
    for client in students:
        t0 = time.perf_counter()
        answer = client.post(f"/assignments/{aid}/submissions", json={"script": script})
        upload_s.append(time.perf_counter() - t0)
        if answer.status_code != 201:
            raise SystemExit(f"bench/grading.py: a submission was refused: {answer.text}")
        ids.append(answer.json()["id"])
    return ids, upload_s


def wait_done(staff: httpx.Client, ids: list[int], timeout_s: float,
              sleep: Callable[[float], None] = time.sleep) -> list[dict]:
    """Poll until every submission is ``done`` (at most ``POLL_BATCH`` GETs a sweep, the
    oldest unfinished first); the submissions in ``ids``' order. SystemExit at the timeout."""
    pending, found = list(ids), {}
    deadline = time.monotonic() + timeout_s
    while pending:
        for sid in pending[:POLL_BATCH]:
            sub = staff.get(f"/submissions/{sid}").json()
            if sub["status"] == "done":
                found[sid] = sub
        pending = [sid for sid in pending if sid not in found]
        if pending and time.monotonic() > deadline:
            raise SystemExit(f"bench/grading.py: {len(pending)} of {len(ids)} submissions "
                             f"not graded within {timeout_s:.0f} s")
        if pending:
            sleep(POLL_PERIOD_S)
    return [found[sid] for sid in ids]


def graded_runs(staff: httpx.Client, submissions: list[dict]) -> list[dict]:
    """Every run of the submissions, as ``GET /runs/{id}`` answers it (for the staff)."""
    return [staff.get(f"/runs/{r['id']}").json() for s in submissions for r in s["runs"]]


def check_runs(runs: list[dict]) -> None:
    """SystemExit naming the first run that was not graded ``done`` (a benchmark of a
    failing grader measures nothing)."""
    for run in runs:
        if run["status"] != "done":
            raise SystemExit(f"bench/grading.py: run {run['id']} ({run['scenario']}) is "
                             f"{run['status']}: {run['failure_reason']}")


def burst_line(submissions: list[dict], runs: list[dict], upload_s: list[float],
               workers: int) -> dict:
    """The burst's figures from the server's timestamps (seconds)."""
    when = datetime.fromisoformat
    finished: dict[int, datetime] = {}
    for run in runs:
        end = when(run["finished_at"])
        finished[run["submission_id"]] = max(finished.get(run["submission_id"], end), end)
    latency = [(finished[s["id"]] - when(s["submitted_at"])).total_seconds()
               for s in submissions]
    first = min(when(s["submitted_at"]) for s in submissions)
    span_s = (max(finished.values()) - first).total_seconds()
    busy_s = sum((when(r["finished_at"]) - when(r["started_at"])).total_seconds() for r in runs)
    goal_s = GOAL_CLASS_S * len(submissions) / GOAL_CLASS_SIZE
    return {"bench": "grading", "workload": "burst", "assignment": SLUG,
            "submissions": len(submissions), "runs": len(runs), "workers": workers,
            "graded_s": round(span_s, 2), "runs_per_min": round(len(runs) / span_s * 60, 1),
            "latency_p50_s": round(percentile(latency, 50), 2),
            "latency_p99_s": round(percentile(latency, 99), 2),
            "run_mean_s": round(busy_s / len(runs), 3),
            "upload_p50_s": round(percentile(upload_s, 50), 4),
            "mean_score": round(sum(s["score"] for s in submissions) / len(submissions), 2),
            "goal_graded_s": goal_s, "goal_met": span_s <= goal_s,
            "loadavg_1m_at_end": round(os.getloadavg()[0], 2)}


def sandbox_lines(loaded: LoadedAssignment, script: str, repeats: int) -> list[dict]:
    """The solution in ``bubblewrap`` and ``none`` mode, interleaved, with the ratio line and
    the verdict against the 0.3 s goal."""
    calm = next(s for s in loaded.spec.scenarios if s.kind == "validation")
    lines = [{**line, "bench": "grading"} for line in
             workload(SLUG, script, loaded.spec.engine_config(calm), repeats)]
    lines[-1]["goal_overhead_s"] = GOAL_OVERHEAD_S
    lines[-1]["goal_met"] = lines[-1]["overhead_s"] < GOAL_OVERHEAD_S
    return lines


def grade_line(loaded: LoadedAssignment, script: str, repeats: int) -> dict:
    """One scenario graded in this process as a worker grades it (bubblewrap), median wall
    seconds, split into the sandboxed run and the rest (report, formation checks, rubric):
    the single-run cost the burst's ``run_mean_s`` is compared with."""
    calm = next(s for s in loaded.spec.scenarios if s.kind == "validation")
    walls, runs = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        graded = grade_scenario(loaded, calm.name, script, mode="bubblewrap")
        walls.append(time.perf_counter() - t0)
        runs.append(graded.result.run_s)
    wall, run = statistics.median(walls), statistics.median(runs)
    return {"bench": "grading", "workload": SLUG, "mode": "grade_scenario",
            "repeats": repeats, "total_s": round(wall, 4), "sandbox_s": round(run, 4),
            "scoring_s": round(wall - run, 4)}


def children_cpu_s() -> float:
    """User + system CPU seconds of this process's finished (waited-for) children."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def cpu_line(loaded: LoadedAssignment, script: str, repeats: int) -> dict:
    """CPU seconds of one graded run of the calm scenario by phase, medians over ``repeats``.
    The grader's side, as thread CPU of this process: launching the sandbox, serving the
    script (the pump, the requests' JSON and the engine stepping), tearing down and finishing
    the show (the runner's ``*_cpu_s`` timings), scoring (report, formation checks, rubric),
    writing the artefacts. The guest's side (interpreter, imports, the script) from the same
    script run unsandboxed (``mode="none"``), whose interpreter is this process's child:
    bubblewrap's pid namespace hides a sandboxed guest from ``getrusage``."""
    calm = next(s for s in loaded.spec.scenarios if s.kind == "validation")
    config = loaded.spec.engine_config(calm)
    limits = Limits(wall_s=loaded.spec.constraints.wall_limit_s)
    rows = []
    for _ in range(repeats):
        run = run_sandboxed(script, config, limits, "bubblewrap")
        t0 = time.thread_time()
        result, report = score_flight(loaded, calm.name, run.recording, run.outcome,
                                      run.message, run.timings["total_s"])
        t1 = time.thread_time()
        with tempfile.TemporaryDirectory(prefix="showlab-bench-") as tmp:
            write_artefacts(Path(tmp), 1, ScenarioRun(result, report, run.recording, "",
                                                      run.stdout, run.stderr))
        t2 = time.thread_time()
        g0 = children_cpu_s()
        run_sandboxed(script, config, limits, "none")
        rows.append({"sandbox_start_cpu_s": run.timings["start_cpu_s"],
                     "serve_cpu_s": run.timings["serve_cpu_s"],
                     "finish_cpu_s": run.timings["finish_cpu_s"],
                     "scoring_cpu_s": t1 - t0, "artefacts_cpu_s": t2 - t1,
                     "guest_cpu_s": children_cpu_s() - g0})
    line = {key: round(statistics.median(r[key] for r in rows), 4) for key in rows[0]}
    line["grader_cpu_s"] = round(sum(v for k, v in line.items() if k != "guest_cpu_s"), 4)
    line["run_cpu_s"] = round(line["grader_cpu_s"] + line["guest_cpu_s"], 4)
    return {"bench": "grading", "workload": SLUG, "mode": "cpu", "repeats": repeats, **line}


def burst(n: int, workers: int, script: str, timeout_s: float) -> dict:
    """Start a server, grade ``n`` students' submissions, stop it; the burst line."""
    with tempfile.TemporaryDirectory(prefix="showlab-bench-") as tmp:
        folder = Path(tmp)
        server = LiveServer(folder / "data", SHOWLAB_WORKERS=str(workers),
                            SHOWLAB_WORKER_POLL_S="0.5", SHOWLAB_DEMO="1")
        server.start()
        clients: list[httpx.Client] = []
        try:
            demo = demo_logins(server.output)
            students = [(u, p) for u, (role, p) in demo.items() if role == "student"][:n]
            students += add_students(server, n - len(students), folder).items()
            for username, password in students:
                clients.append(login(server, username, password))
            staff = login(server, "instructor", demo["instructor"][1])
            clients.append(staff)
            aid = assignment_id(staff)
            ids, upload_s = submit_all(clients[:-1], aid, script)
            submissions = wait_done(staff, ids, timeout_s)
            runs = graded_runs(staff, submissions)
        finally:
            for client in clients:
                client.close()
            server.stop()
    check_runs(runs)
    return burst_line(submissions, runs, upload_s, workers)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--submissions", type=int, default=100,
                        help="students, one submission each (default 100)")
    parser.add_argument("--workers", type=int, default=2, help="grading threads (default 2)")
    parser.add_argument("--repeats", type=int, default=5,
                        help="sandbox runs per mode (median kept)")
    parser.add_argument("--timeout", type=float, default=900.0,
                        help="seconds to wait for the burst's results")
    parser.add_argument("--quick", action="store_true",
                        help="4 submissions and 1 sandbox repeat: proves the benchmark works")
    args = parser.parse_args(argv)
    if args.quick:
        args.submissions, args.repeats = 4, 1
    if args.submissions < 1 or args.workers < 1 or args.repeats < 1:
        parser.error("--submissions, --workers and --repeats must be at least 1")
    loaded = load_assignment(ROOT / "assignments" / SLUG)
    script = loaded.read("solution.py")
    for line in sandbox_lines(loaded, script, args.repeats):
        print(json.dumps(line), flush=True)
    print(json.dumps(grade_line(loaded, script, args.repeats)), flush=True)
    print(json.dumps(cpu_line(loaded, script, args.repeats)), flush=True)
    print(json.dumps(burst(args.submissions, args.workers, script, args.timeout)), flush=True)


if __name__ == "__main__":
    main()
