"""The geofence check of every drone in one pass."""

from __future__ import annotations

import numpy as np

from server.sim.kernels.jit import kernel


@kernel
def fence_breaches(pos: np.ndarray, lo: np.ndarray, hi: np.ndarray, outside: np.ndarray,
                   breached: np.ndarray) -> int:
    """Which drones have left the box ``lo``..``hi`` (3,) m since the last check.

    ``pos`` (3, N) m; ``outside`` (N,) bool says who was outside at the last check and is
    updated; the ids of the drones that are outside now and were not then go, in increasing
    order, to the start of ``breached`` (N,); returns how many there are.
    """
    count = 0
    for i in range(pos.shape[1]):
        out = False
        for c in range(3):
            if pos[c, i] < lo[c] or pos[c, i] > hi[c]:
                out = True
        if out and not outside[i]:
            breached[count] = i
            count += 1
        outside[i] = out
    return count
