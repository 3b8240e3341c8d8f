"""``showlab worker [--concurrency N] [--mode auto|bubblewrap|rlimits]``: grade runs from the
PostgreSQL job queue (SHOWLAB_QUEUE=procrastinate), on this machine or any other.

It uses the server's settings (SHOWLAB_DATABASE_URL, SHOWLAB_QUEUE, SHOWLAB_DATA_DIR: the
artefacts go to the data folder the server reads, SHOWLAB_ASSIGNMENTS_DIR: the same assignment
folders; see docs/workers.md), upgrades the database schema if needed, and grades N runs at a
time in the sandbox. SIGTERM or Ctrl-C: it takes no new run, lets the runs it holds finish,
and exits 0; a second signal ends it at once (its runs are then retried once by another
worker, as after a crash). Exit 2 when the settings cannot work (e.g. an SQLite database).
"""

from __future__ import annotations

import argparse
import asyncio
import logging
import sys

EXIT_BAD_INPUT = 2


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--concurrency", type=int, default=1, metavar="N",
                   help="runs graded at a time (default 1; about one per core)")
    p.add_argument("--mode", choices=("auto", "bubblewrap", "rlimits"), default="auto",
                   help="sandbox: bubblewrap where it works else rlimits (auto, default), "
                   "bubblewrap or fail, or rlimits only")
    p.set_defaults(func=work)


def work(args: argparse.Namespace) -> int:
    from server.api.state import load_catalogue
    from server.db.engine import make_engine, make_session_factory
    from server.db.migrate import upgrade
    from server.errors import ShowlabError
    from server.grading.tasks import Grader, JobWorker, ensure_schema, require_procrastinate
    from server.settings import Settings

    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    if args.concurrency < 1:
        print("showlab worker: --concurrency must be at least 1", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        settings = Settings()
        require_procrastinate(settings, "showlab worker")
        settings.ensure_data_dir()
        engine = make_engine(settings.database)
        upgrade(engine)
        ensure_schema(engine)
    except (ShowlabError, OSError, ValueError) as exc:
        print(f"showlab worker: {getattr(exc, 'message', exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    grader = Grader(settings, make_session_factory(engine), load_catalogue(settings),
                    settings.data_dir, args.mode)
    worker = JobWorker(grader, args.concurrency)
    logging.getLogger("showlab.worker").info(
        "worker %s: %d at a time, artefacts in %s", grader.name, args.concurrency,
        settings.data_dir.resolve())
    asyncio.run(worker.run())
    engine.dispose()
    return 0
