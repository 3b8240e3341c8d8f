"""``showlab submit ASSIGNMENT SCRIPT``: submit a script to the course server, wait for its
grading and print the result.

ASSIGNMENT is the assignment's id or its folder name (e.g. ``crossing_swap``; it must name
one assignment among your courses). The server and your API token come from
``SHOWLAB_SERVER`` (e.g. ``http://127.0.0.1:8000``) and ``SHOWLAB_TOKEN`` (make one with
``POST /api/v1/tokens``). Prints each scenario's status and score, and the submission's
score once every run finished (hidden test scores show only once your instructor publishes
them). Exit status 0 when graded, 1 when a run could not be graded or the wait timed out,
2 for bad input (no token, unknown assignment, a refused script: the server's reason).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

EXIT_NOT_GRADED = 1
EXIT_BAD_INPUT = 2
NOT_GRADED = {"failed", "cancelled"}


class SubmitError(Exception):
    """A problem to print as one line, with the exit status."""

    def __init__(self, message: str, status: int = EXIT_BAD_INPUT) -> None:
        super().__init__(message)
        self.status = status


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("assignment", metavar="ASSIGNMENT", help="assignment id or folder name")
    p.add_argument("script", metavar="SCRIPT", type=Path, help="your Python script")
    p.add_argument("--no-wait", action="store_true", help="submit and return at once")
    p.add_argument("--timeout", type=float, default=600.0, metavar="S",
                   help="give up waiting after S seconds (default 600)")
    p.set_defaults(func=submit)


def submit(args: argparse.Namespace) -> int:
    import httpx

    try:
        server, token = _environment()
        script = _read(args.script)
        with httpx.Client(base_url=f"{server.rstrip('/')}/api/v1", timeout=60.0,
                          headers={"Authorization": f"Bearer {token}"}) as client:
            aid = _assignment_id(client, args.assignment)
            sub = _call(client, "POST", f"/assignments/{aid}/submissions",
                        files={"script": (args.script.name, script, "text/x-python")})
            late = f", {sub['late_days']} day(s) late" if sub["late"] else ""
            print(f"submitted {args.script.name} as version {sub['version']} "
                  f"(submission {sub['id']}{late})", flush=True)
            if args.no_wait:
                return 0
            sub = _wait(client, sub["id"], args.timeout)
    except SubmitError as exc:
        print(f"showlab submit: {exc}", file=sys.stderr)
        return exc.status
    except httpx.TransportError as exc:
        print(f"showlab submit: cannot reach {server}: {exc}", file=sys.stderr)
        return EXIT_NOT_GRADED
    _print_result(sub)
    return EXIT_NOT_GRADED if any(r["status"] in NOT_GRADED for r in sub["runs"]) else 0


def _environment() -> tuple[str, str]:
    server, token = os.environ.get("SHOWLAB_SERVER", ""), os.environ.get("SHOWLAB_TOKEN", "")
    if not server or not token:
        raise SubmitError("set SHOWLAB_SERVER (e.g. http://127.0.0.1:8000) and SHOWLAB_TOKEN "
                          "(an API token: POST /api/v1/tokens after logging in)")
    return server, token


def _read(path: Path) -> bytes:
    try:
        return path.read_bytes()
    except OSError as exc:
        raise SubmitError(f"cannot read {path}: {exc.strerror}") from None


def _call(client, method: str, path: str, **kwargs) -> dict:
    """The answer's JSON; SubmitError with the server's message for an error answer."""
    answer = client.request(method, path, **kwargs)
    if answer.is_success:
        return answer.json()
    try:
        message = answer.json()["error"]["message"]
    except (ValueError, KeyError, TypeError):
        message = answer.text[:200]
    raise SubmitError(f"the server answered {answer.status_code}: {message}",
                      EXIT_NOT_GRADED if answer.status_code >= 500 else EXIT_BAD_INPUT)


def _assignment_id(client, name: str) -> int:
    if name.isdigit():
        return int(name)
    found = []
    for course in _call(client, "GET", "/courses", params={"limit": 200})["items"]:
        listed = _call(client, "GET", f"/courses/{course['id']}/assignments",
                       params={"limit": 200})
        found += [(course["code"], a["id"]) for a in listed["items"] if a["slug"] == name]
    if len(found) != 1:
        where = ", ".join(f"{code}: id {i}" for code, i in found)
        raise SubmitError(f"no assignment {name!r} in your courses" if not found else
                          f"{name!r} is in several of your courses ({where}); give the id")
    return found[0][1]


def _wait(client, submission_id: int, timeout_s: float) -> dict:
    deadline = time.monotonic() + timeout_s
    while True:
        sub = _call(client, "GET", f"/submissions/{submission_id}")
        if sub["status"] == "done":
            return sub
        if time.monotonic() > deadline:
            raise SubmitError(f"not graded after {timeout_s:g} s (status {sub['status']}); "
                              f"look later: GET /api/v1/submissions/{submission_id}",
                              EXIT_NOT_GRADED)
        time.sleep(1.0)


def _print_result(sub: dict) -> None:
    for r in sub["runs"]:
        score = "hidden" if r["score"] is None else f"{r['score']:.1f} / {r['max_score']:.1f}"
        print(f"  {r['scenario']:<20} {r['visibility']:<10} {r['status']:<10} {score}"
              f"   (GET /api/v1/runs/{r['id']})")
    if sub["score"] is None:
        print("score: hidden until your instructor publishes it")
    else:
        print(f"score: {sub['score']:.1f} / {sub['max_score']:.1f}"
              + (f" (before the late penalty {sub['raw_score']:.1f})" if sub["late"] else ""))
