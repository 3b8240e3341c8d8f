"""``showlab serve [--host HOST] [--port PORT] [--workers N]``: run the course server (the JSON
API under /api/v1, OpenAPI at /docs) with uvicorn, and N grading workers (threads that take
queued runs from the database and grade them in the sandbox; default 2, SHOWLAB_WORKERS).
Runs a previous server left unfinished are queued again (once) at start.

With SHOWLAB_QUEUE=procrastinate (PostgreSQL) runs become jobs for `showlab worker`
processes on any machine, and the server grades nothing itself unless --workers N (or
SHOWLAB_WORKERS) asks.

Settings come from SHOWLAB_* variables; with none, everything is kept in ./showlab-data (an
SQLite database). The database is upgraded to the newest schema at start. On the first start
of that embedded default, demo logins (an instructor, two students, a demo course) are made and
printed once; SHOWLAB_DEMO=0 turns that off (an external database gets none unless
SHOWLAB_DEMO=1). Stop it with Ctrl-C.
"""

from __future__ import annotations

import argparse
import sys
import threading
from collections.abc import Callable

EXIT_BAD_INPUT = 2
#: How long a stopping server waits for its job worker's current runs, s.
STOP_TIMEOUT_S = 5.0


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--host", default=None, help="address to listen on (default 127.0.0.1; "
                   "0.0.0.0 for every interface)")
    p.add_argument("--port", type=int, default=None, help="port (default 8000; 0: any free)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="grading worker threads (default 2; 0: grade nothing, runs stay queued; "
                   "with SHOWLAB_QUEUE=procrastinate default 0: `showlab worker` grades)")
    p.set_defaults(func=serve)


def serve(args: argparse.Namespace) -> int:
    import uvicorn

    from server.accounts.demo import LOGINS_FILE, format_logins, save_logins
    from server.api.app import create_app
    from server.api.lifespan import at_shutdown
    from server.api.state import open_state
    from server.errors import ShowlabError
    from server.sessions.socket_handoff import HandoffWebSocketProtocol
    from server.settings import Settings

    overrides = {k: v for k, v in (("host", args.host), ("port", args.port),
                                   ("workers", args.workers)) if v is not None}
    try:
        settings = Settings(**overrides)
        state, logins = open_state(settings)
    except (ShowlabError, OSError, ValueError) as exc:
        print(f"showlab serve: {getattr(exc, 'message', exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    url = f"http://{settings.host}:{settings.port}/"
    if logins:
        text = format_logins(logins, url)
        print(text, f"(kept in {save_logins(settings.data_dir, text)})", sep="\n")
    elif (settings.data_dir / LOGINS_FILE).exists():
        print(f"Demo logins: {settings.data_dir / LOGINS_FILE}")
    print(f"Showlab is starting at {url} (pages; the API's documentation at {url}docs)",
          flush=True)
    app = create_app(settings, state)
    stop = _once(_start_workers(state))
    at_shutdown(app, stop)  # a SIGTERM ends the process inside uvicorn.run, after its shutdown
    try:
        uvicorn.run(app, host=settings.host, port=settings.port, log_level="info",
                    proxy_headers=True, ws=HandoffWebSocketProtocol)
    finally:
        stop()  # uvicorn returned instead (Ctrl-C, or it could not start)
    return 0


def _once(stop: Callable[[], None]) -> Callable[[], None]:
    """``stop`` that does its work the first time it is called only."""
    lock, done = threading.Lock(), []

    def once() -> None:
        with lock:
            if not done:
                done.append(True)
                stop()
    return once


def _start_workers(state) -> Callable[[], None]:
    """The server's own graders; returns what stops them. Embedded queue: recover the runs
    a killed server left, then ``settings.workers`` threads. procrastinate queue: none unless
    ``--workers N`` or ``SHOWLAB_WORKERS`` asks (then one job worker grading N at a time); no
    recover, since remote workers may hold runs (their sweep retries a dead worker's)."""
    from server.grading.queue import WorkerPool, recover

    settings = state.settings
    if settings.queue == "procrastinate":
        asked = settings.workers if "workers" in settings.model_fields_set else 0
        if not asked:
            return lambda: None
        from server.grading.tasks import Grader, JobWorker

        worker = JobWorker(Grader(settings, state.sessions, state.catalogue, settings.data_dir),
                           asked, handle_signals=False)
        thread = worker.start_thread()

        def stop() -> None:
            worker.stop()
            thread.join(STOP_TIMEOUT_S)
        return stop
    recover(state.sessions)
    pool = WorkerPool(state.sessions, state.catalogue, settings.data_dir, settings.workers,
                      settings.worker_poll_s).start()
    return pool.stop
