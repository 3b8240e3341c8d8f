"""The one way the simulator compiles a kernel: :func:`kernel`.

``kernel`` is :func:`numba.njit` with the project's settings:

* ``cache=True``: compiled code is kept in ``__pycache__`` beside the module (or, where the
  package is read-only, in the user's cache: :func:`cache_dir`), so only the first run on a
  machine pays for compiling (about ten seconds for all the kernels);
* ``error_model="numpy"``: division by zero gives inf/NaN as numpy does, without a check per
  division;
* no ``fastmath`` and no ``parallel``: the same inputs give the same bits on every run, which
  the simulator's determinism (same seed, same recording) relies on;
* ``nogil=True``: a live viewer's server thread keeps running while a step computes;
* by default no reference counting of arrays (numba's ``_nrt=False``): the kernel works in
  place on the arrays it is given and allocates none. Counting costs an atomic operation per
  array per call of one kernel from another: a per-drone helper that writes an array made a
  10 000-drone pass fifteen times slower with it than without. A kernel that must create
  arrays (an output whose size it finds out) is declared ``@kernel(allocates=True)``; call it
  once per pass, never per drone. (Without it, numba's message for an allocation is "Only
  accept returning of array passed into the function as argument".)
* a per-drone helper called inside another kernel's loop is declared ``@kernel(inline=True)``:
  numba inlines it into the caller. A real call per drone costs about as much as the work (the
  setpoint pass took 105 instead of 44 us at 10 000 drones).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path


def cache_dir(package_writable: bool, environ: dict[str, str]) -> str | None:
    """Where numba should cache compiled kernels, if not beside their modules.

    ``None`` (numba's default, ``__pycache__`` beside each module) when ``NUMBA_CACHE_DIR`` is
    set already or the package's folder is writable; else the user's cache,
    ``$XDG_CACHE_HOME`` or ``~/.cache``, under ``showlab/numba`` (an install in a read-only
    place, e.g. a system site-packages or a container image, would otherwise compile every
    kernel on every run).
    """
    if "NUMBA_CACHE_DIR" in environ or package_writable:
        return None
    base = Path(environ["XDG_CACHE_HOME"]) if environ.get("XDG_CACHE_HOME") else (
        Path.home() / ".cache")
    return str(base / "showlab" / "numba")


_CACHE_DIR = cache_dir(os.access(Path(__file__).parent, os.W_OK), dict(os.environ))
if _CACHE_DIR is not None:  # numba reads it when it is first imported, just below
    os.environ["NUMBA_CACHE_DIR"] = _CACHE_DIR

import numba  # noqa: E402  (after choosing the cache directory)


def kernel(function: Callable | None = None, *, allocates: bool = False, inline: bool = False):
    """Compile ``function`` (a plain-Python loop over numpy arrays) with the project's settings;
    as ``@kernel``, ``@kernel(allocates=True)`` or ``@kernel(inline=True)``."""

    def compile_(f: Callable):
        return numba.njit(cache=True, nogil=True, error_model="numpy", fastmath=False,
                          _nrt=allocates, inline="always" if inline else "never")(f)

    return compile_ if function is None else compile_(function)
