"""A genetic algorithm over intermediate waypoints, with the seed fitness

    F = 1 / (J + alpha * sum over pairs of max(0, d_safe - d_min(i, j))^2)

where ``J`` is the makespan (the longest path of any drone, metres) and ``d_min(i, j)`` the
exact closest approach of drones i and j over the whole transition.

Genome: for every drone, ``n_waypoints`` offsets (metres) from the evenly spaced points of its
straight line to its assigned goal. Drone ``i`` flies start -> waypoint 1 -> ... -> goal; all
drones pass waypoint ``k`` together (shared times, one smooth scaling per segment), so between
waypoints the relative motion of a pair is a straight line and its closest approach is exact
from the waypoints alone. The first individual is the straight-line (CAPT-like) plan.

Each generation: elitism (the best ``elite`` survive unchanged), tournament selection,
per-drone uniform crossover, Gaussian mutation of a drone's waypoints with probability
``mutation_rate``. The whole population is scored in one vectorized call of
:func:`planner.collision.pairwise_closest_approach` (individuals side by side, far apart).
Deterministic for a given ``seed``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.collision import pairwise_closest_approach
from planner.limits import DroneLimits
from planner.trajectories.goals import assign_goals, keep_apart_m
from planner.trajectories.plan import Plan, from_moves


@dataclass
class GeneticResult:
    """The best plan, its fitness, and the best-so-far fitness after each generation
    (``history[0]`` is the initial population's best; non-decreasing)."""

    plan: Plan
    fitness: float
    history: np.ndarray
    offsets_m: np.ndarray


def _waypoints(starts: np.ndarray, targets: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """(P, N, W + 2, 3) waypoints of every individual from offsets (P, N, W, 3)."""
    w = offsets.shape[2]
    frac = np.arange(1, w + 1) / (w + 1)
    line = starts[:, None] + frac[None, :, None] * (targets - starts)[:, None]
    mids = line[None] + offsets
    p = offsets.shape[0]
    ends = (np.broadcast_to(starts[None, :, None], (p, *starts.shape[:1], 1, 3)),
            np.broadcast_to(targets[None, :, None], (p, *targets.shape[:1], 1, 3)))
    return np.concatenate([ends[0], mids, ends[1]], axis=2)


def fitness(waypoints: np.ndarray, d_safe_m: float, alpha: float) -> np.ndarray:
    """(P,) seed fitness of each individual's waypoints (P, N, K, 3) (module docstring)."""
    p, n, k, _ = waypoints.shape
    makespan = np.linalg.norm(np.diff(waypoints, axis=2), axis=3).sum(axis=2).max(axis=1)
    if n < 2:
        return 1.0 / makespan
    lo, hi = waypoints.min(axis=(0, 1, 2)), waypoints.max(axis=(0, 1, 2))
    gap = float(np.linalg.norm(hi - lo)) + 4.0 * d_safe_m
    side_by_side = waypoints + (np.arange(p) * gap)[:, None, None, None] * np.array([1.0, 0, 0])
    pos = side_by_side.reshape(p * n, k, 3).transpose(1, 0, 2)
    found = pairwise_closest_approach(np.arange(k, dtype=np.float64), pos, d_safe_m)
    shortfall = np.maximum(0.0, d_safe_m - found.d_min_m) ** 2
    penalty = np.bincount(np.asarray(found.i) // n, weights=shortfall, minlength=p)
    return 1.0 / (makespan + alpha * penalty)


def genetic(starts: np.ndarray, goals: np.ndarray, limits: DroneLimits | None = None, *,
            d_safe_m: float | None = None, alpha: float = 100.0, population: int = 40,
            generations: int = 60, mutation_rate: float = 0.1, mutation_sigma_m: float = 1.0,
            crossover_rate: float = 0.9, elite: int = 2, tournament: int = 3,
            n_waypoints: int = 1, max_offset_m: float = 5.0, seed: int = 0,
            assignment: str = "min_sum_squares", extra: str = "hold",
            scaling: str = "min_jerk") -> GeneticResult:
    """Evolve waypoints for the transition ``starts`` (N, 3) -> ``goals`` (M, 3).

    ``d_safe_m`` is the distance the penalty asks for (default:
    :func:`~planner.trajectories.goals.keep_apart_m`, what the scoring needs); ``alpha``
    weighs the separation penalty (1/m); offsets are clipped to ``max_offset_m`` per
    axis. Returns the best plan (timed as short as the limits allow), its fitness and history.
    """
    if population < 2 or generations < 0 or not 0 <= elite < population:
        raise ValueError("need population >= 2, generations >= 0 and 0 <= elite < population")
    if not (0 <= mutation_rate <= 1 and 0 <= crossover_rate <= 1) or n_waypoints < 1:
        raise ValueError("mutation_rate and crossover_rate must be in [0, 1], n_waypoints >= 1")
    limits = limits or DroneLimits()
    d = keep_apart_m(d_safe_m)
    goal_of, targets = assign_goals(starts, goals, assignment, extra)
    starts = np.asarray(starts, dtype=np.float64)
    n = len(starts)
    rng = np.random.default_rng(seed)
    pop = rng.normal(0.0, mutation_sigma_m, (population, n, n_waypoints, 3))
    pop[0] = 0.0
    pop = np.clip(pop, -max_offset_m, max_offset_m)
    fit = fitness(_waypoints(starts, targets, pop), d, alpha)
    history = [float(fit.max())]
    for _ in range(generations):
        order = np.argsort(-fit, kind="stable")
        elites = pop[order[:elite]]
        n_child = population - elite
        contenders = rng.integers(0, population, (2, n_child, tournament))
        winners = np.take_along_axis(contenders, np.argmax(fit[contenders], axis=2)[..., None],
                                     axis=2)[..., 0]
        mum, dad = pop[winners[0]], pop[winners[1]]
        cross = (rng.random(n_child) < crossover_rate)[:, None] & (rng.random((n_child, n)) < 0.5)
        child = np.where(cross[:, :, None, None], dad, mum)
        mutate = rng.random((n_child, n)) < mutation_rate
        noise = rng.normal(0.0, mutation_sigma_m, child.shape)
        child = np.clip(child + mutate[:, :, None, None] * noise, -max_offset_m, max_offset_m)
        pop = np.concatenate([elites, child])
        fit = np.concatenate([fit[order[:elite]],
                              fitness(_waypoints(starts, targets, child), d, alpha)])
        history.append(max(history[-1], float(fit.max())))
    best = int(np.argmax(fit))
    positions = _waypoints(starts, targets, pop[best : best + 1])[0]
    meta = {"goal_of": goal_of.tolist(), "assignment": assignment, "d_safe_m": d,
            "alpha": alpha, "population": population, "generations": generations,
            "mutation_rate": mutation_rate, "seed": seed, "fitness": float(fit[best]),
            "fitness_history": history}
    plan = from_moves(positions, limits, scaling=scaling, targets=targets, method="genetic",
                      meta=meta)
    return GeneticResult(plan, float(fit[best]), np.asarray(history), pop[best])
