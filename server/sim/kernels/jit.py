"""The one way the simulator compiles a kernel: :func:`kernel`.

``kernel`` is :func:`numba.njit` with the project's settings:

* ``cache=True``: compiled code is kept in ``__pycache__`` beside the module, so only the first
  run on a machine pays for compiling (about a second per kernel);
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

from collections.abc import Callable

import numba


def kernel(function: Callable | None = None, *, allocates: bool = False, inline: bool = False):
    """Compile ``function`` (a plain-Python loop over numpy arrays) with the project's settings;
    as ``@kernel``, ``@kernel(allocates=True)`` or ``@kernel(inline=True)``."""

    def compile_(f: Callable):
        return numba.njit(cache=True, nogil=True, error_model="numpy", fastmath=False,
                          _nrt=allocates, inline="always" if inline else "never")(f)

    return compile_ if function is None else compile_(function)
