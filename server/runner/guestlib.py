"""The guest's copy of the project's packages (``client_api``, ``planner``), with bytecode.

The guest runs ``python -B`` on read-only mounts, so it can write no bytecode, and a source
tree without ``__pycache__`` (a checkout, a process with ``PYTHONDONTWRITEBYTECODE``) was
compiled anew by every run's interpreter: about 0.15 s of CPU a run for the modules a
16-drone script imports. :func:`guest_library` copies both packages once per process into a
private folder, compiles them there (``compileall``: the same ``cpython-3X`` tag as the guest's
``/usr/bin/python3.X``), and the sandbox mounts that folder instead of the source tree.

Invariants: the copy is made by the host, never written by a guest (read-only for every
account: files 0444, folders 0555; mounted read-only under bubblewrap); it is taken once per
process, so a run flies the package code the worker started with; it is removed at exit.
"""

from __future__ import annotations

import atexit
import compileall
import functools
import os
import shutil
import stat
import tempfile
from pathlib import Path

import client_api
import planner

#: The packages a guest may import from the project, by name.
PACKAGES = {"client_api": client_api, "planner": planner}


@functools.cache
def guest_library() -> Path:
    """The folder holding the compiled copy of every package in :data:`PACKAGES` (made on the
    first call in this process)."""
    folder = Path(tempfile.mkdtemp(prefix="showlab-guest-lib-"))
    atexit.register(_remove, folder)
    for name, package in PACKAGES.items():
        shutil.copytree(Path(package.__path__[0]), folder / name,
                        ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    if not compileall.compile_dir(folder, quiet=2, workers=1):
        raise RuntimeError(f"the guest's packages in {folder} did not compile")
    _read_only(folder)
    return folder


def _read_only(folder: Path) -> None:
    """Files 0444 and folders 0555, from the bottom up: readable, not writable, by anyone."""
    for root, dirs, files in os.walk(folder, topdown=False):
        for name in files:
            os.chmod(os.path.join(root, name), 0o444)
        for name in dirs:
            os.chmod(os.path.join(root, name), 0o555)
    os.chmod(folder, 0o555)


def _remove(folder: Path) -> None:
    """Delete the copy (its folders made writable first, top down)."""
    for root, _dirs, _files in os.walk(folder):
        os.chmod(root, stat.S_IRWXU)
    shutil.rmtree(folder, ignore_errors=True)
