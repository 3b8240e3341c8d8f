"""Leader policies that need no training: the pure-APF leader of the seeds' baseline.

APF leader: steer towards the combined force F = F_att + F_rep,
a = clip(k_h θ_F, −1, 1) with θ_F the force's bearing relative to the heading (state index 3,
already divided by π), so it turns at full rate once the force is more than π/k_h off.
"""

from __future__ import annotations

import numpy as np


def apf_leader(obs: np.ndarray, k_h: float = 4.0) -> np.ndarray:
    """Heading-rate actions (K,) in [−1, 1] for states ``obs`` (K, 5)."""
    return np.clip(k_h * np.asarray(obs)[:, 3], -1.0, 1.0)
