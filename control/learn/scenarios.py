"""The three obstacle fields of the seeds' Monte Carlo tests, sampled for K worlds at once.

Every world starts at the origin heading roughly at its goal (± 30°), the goal 300–500 m away
on a random bearing; M circular obstacles sit in the corridor between them (along-track
fraction 0.25–0.8, across-track N(0, σ)), so they are in the way without covering start or
goal. ``random`` is the field the leader trains on; ``large_sparse`` and ``small_dense`` are
the unseen fields; ``open`` has no obstacles. Units metres, radians.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Scenario:
    """``count`` obstacles of radius U(r_lo, r_hi) m, across-track spread ``spread_m``."""

    name: str
    count: int
    r_lo: float
    r_hi: float
    spread_m: float


SCENARIOS = {
    "random": Scenario("random", 5, 10.0, 25.0, 40.0),
    "large_sparse": Scenario("large_sparse", 3, 30.0, 45.0, 30.0),
    "small_dense": Scenario("small_dense", 14, 4.0, 10.0, 60.0),
    # no obstacles: the goal-seeking and formation-keeping part of the task alone
    "open": Scenario("open", 0, 0.0, 0.0, 0.0),
}

#: The seeds' three Monte Carlo fields (what ``showlab learn eval`` runs by default).
PAPER_SCENARIOS = ("random", "large_sparse", "small_dense")


def scenario(name: str) -> Scenario:
    """The named scenario, or a ValueError listing the names."""
    try:
        return SCENARIOS[name]
    except KeyError:
        raise ValueError(f"unknown scenario {name!r}; choose one of "
                         f"{', '.join(SCENARIOS)}") from None


@dataclass(frozen=True)
class Worlds:
    """K worlds: ``goal`` (K, 2), ``heading0`` (K,), ``centers`` (K, M, 2), ``radii`` (K, M)."""

    goal: np.ndarray
    heading0: np.ndarray
    centers: np.ndarray
    radii: np.ndarray


def sample(sc: Scenario, rng: np.random.Generator, k: int) -> Worlds:
    """K fresh worlds of scenario ``sc`` drawn from ``rng``."""
    bearing = rng.uniform(-np.pi, np.pi, k)
    dist = rng.uniform(300.0, 500.0, k)
    along = np.stack([np.cos(bearing), np.sin(bearing)], -1)
    across = np.stack([-along[:, 1], along[:, 0]], -1)
    goal = dist[:, None] * along
    t = rng.uniform(0.25, 0.8, (k, sc.count)) * dist[:, None]
    s = rng.normal(0.0, sc.spread_m, (k, sc.count))
    centers = t[..., None] * along[:, None, :] + s[..., None] * across[:, None, :]
    radii = rng.uniform(sc.r_lo, sc.r_hi, (k, sc.count))
    heading0 = bearing + rng.uniform(-np.pi / 6, np.pi / 6, k)
    return Worlds(goal, heading0, centers, radii)
