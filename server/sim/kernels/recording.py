"""Storing one recording sample: positions and velocities cast to float32 in one pass.

The fleets keep vectors as (3, N) float64 rows; a recording stores (N, 3) float32. Copying
with numpy takes one strided pass per column and array; this kernel reads both row sets and
writes both samples in a single pass.
"""

from __future__ import annotations

import numpy as np

from server.sim.kernels.jit import kernel


@kernel
def store_pos_vel(pos_rows: np.ndarray, vel_rows: np.ndarray, pos_out: np.ndarray,
                  vel_out: np.ndarray) -> None:
    """``pos_out[:] = pos_rows.T`` and ``vel_out[:] = vel_rows.T`` (rows (3, N), out (N, 3)),
    cast to the outputs' dtype."""
    for i in range(pos_rows.shape[1]):
        for c in range(3):
            pos_out[i, c] = pos_rows[c, i]
            vel_out[i, c] = vel_rows[c, i]
