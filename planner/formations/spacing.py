"""Minimum-spacing machinery shared by every generator.

Two ways a generator meets ``spacing_m`` (the minimum distance between any two points, metres):

* analytic shapes (grid, ring, sphere ...) are sampled at unit size and scaled so the closest
  pair is exactly ``spacing_m`` apart (:func:`scale_to_spacing`), or checked at the size the
  caller asked for (:func:`require_spacing`);
* sampled shapes (text, image, mesh, CSV) pick ``n`` points from a dense candidate set by
  farthest-point sampling, then relax them towards a centroidal layout (:func:`sample_evenly`).

Either way a shape that cannot hold ``n`` points raises :class:`SpacingError` naming the closest
pair and the largest ``n`` that does fit.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from planner.nearest import closest_pair

#: Lloyd relaxation steps applied after farthest-point sampling (each one a KD-tree query).
RELAX_STEPS = 8


class SpacingError(ValueError):
    """A formation cannot hold its points at the requested minimum spacing.

    ``pair`` is the closest pair (i < j), ``distance_m`` their distance and ``largest_n`` the
    most points that fit at this size and spacing (0 when not even one does).
    """

    def __init__(self, name: str, spacing_m: float, pair: tuple[int, int], distance_m: float,
                 largest_n: int) -> None:
        self.pair, self.distance_m, self.largest_n = pair, distance_m, largest_n
        super().__init__(
            f"formation {name!r}: points {pair[0]} and {pair[1]} are {distance_m:.3f} m apart, "
            f"closer than the minimum spacing {spacing_m:.3f} m; at most {largest_n} drones fit "
            f"at this size (use fewer drones, a smaller spacing or a larger size)")


def check_count(n: int) -> None:
    if int(n) != n or n < 1:
        raise ValueError(f"the number of drones must be a positive integer, got {n!r}")


def check_spacing_value(spacing_m: float) -> None:
    if not np.isfinite(spacing_m) or spacing_m <= 0:
        raise ValueError(f"spacing_m must be a positive number of metres, got {spacing_m!r}")


#: Relative margin added when scaling to a spacing, so rounding never lands a pair just short.
SCALE_MARGIN = 1e-9


def scale_to_spacing(unit_points: np.ndarray, spacing_m: float) -> np.ndarray:
    """Scale points (about the origin) so their closest pair is ``spacing_m`` apart (plus a
    relative ``SCALE_MARGIN`` against rounding)."""
    d, _ = closest_pair(unit_points)
    if not np.isfinite(d):
        return unit_points.copy()
    if d <= 0:
        raise ValueError("the shape puts two points on top of each other at every size")
    return unit_points * (spacing_m * (1 + SCALE_MARGIN) / d)


def largest_fitting_n(points_for: Callable[[int], np.ndarray], spacing_m: float,
                      n_max: int) -> int:
    """Largest n <= n_max whose ``points_for(n)`` keeps ``spacing_m``, found by bisection.

    Assumes the closest-pair distance shrinks as n grows (true of every evenly sampled shape).
    """
    lo, hi = 0, n_max  # invariant: lo fits (0 trivially), hi does not
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if closest_pair(points_for(mid))[0] >= spacing_m:
            lo = mid
        else:
            hi = mid
    return lo


def require_spacing(points: np.ndarray, spacing_m: float, name: str,
                    largest_n: Callable[[], int]) -> np.ndarray:
    """Return ``points`` if they keep ``spacing_m``, else raise :class:`SpacingError`.

    ``largest_n`` is only called on failure (it may be expensive).
    """
    d, pair = closest_pair(points)
    if d < spacing_m:
        raise SpacingError(name, spacing_m, pair, d, largest_n())
    return points


def farthest_point_order(candidates: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Greedy farthest-point sampling of ``n`` of ``candidates`` (M, D).

    Returns ``(indices (n,), gap (n,))`` where ``gap[k]`` is the distance from the k-th chosen
    point to the nearest earlier one (``inf`` for the first). ``gap`` never increases, so the
    first ``k`` chosen points keep a spacing of ``gap[k - 1]``. Starts from the candidate
    farthest from the centroid; O(n M) time, O(M) memory, one vectorized pass per point.
    """
    pts = np.asarray(candidates, dtype=np.float64)
    n = min(n, len(pts))
    chosen = np.empty(n, dtype=np.int64)
    gap = np.empty(n, dtype=np.float64)
    first = int(np.argmax(np.einsum("ij,ij->i", pts - pts.mean(0), pts - pts.mean(0))))
    chosen[0], gap[0] = first, np.inf
    d2 = np.einsum("ij,ij->i", pts - pts[first], pts - pts[first])
    for k in range(1, n):
        nxt = int(np.argmax(d2))
        chosen[k], gap[k] = nxt, np.sqrt(d2[nxt])
        diff = pts - pts[nxt]
        np.minimum(d2, np.einsum("ij,ij->i", diff, diff), out=d2)
    return chosen, gap


def relax(points: np.ndarray, candidates: np.ndarray, spacing_m: float,
          steps: int = RELAX_STEPS) -> np.ndarray:
    """Discrete Lloyd relaxation: move each point to the centroid of the candidates nearest
    to it, snapped back onto a candidate (so points stay on the shape). A step is kept only
    while every pair stays at least ``spacing_m`` apart, so the result always keeps it."""
    from scipy.spatial import cKDTree  # here, not at import: see planner.nearest

    cand_tree = cKDTree(candidates)
    current = points
    for _ in range(steps):
        _, owner = cKDTree(current).query(candidates)
        counts = np.bincount(owner, minlength=len(current)).astype(np.float64)
        sums = np.stack([np.bincount(owner, weights=candidates[:, a], minlength=len(current))
                         for a in range(candidates.shape[1])], axis=1)
        centroids = np.where(counts[:, None] > 0, sums / np.maximum(counts, 1)[:, None], current)
        _, snap = cand_tree.query(centroids)
        moved = candidates[snap]
        if len(np.unique(snap)) < len(snap) or closest_pair(moved)[0] < spacing_m:
            break
        current = moved
    return current


def sample_evenly(candidates: np.ndarray, n: int, spacing_m: float, name: str) -> np.ndarray:
    """Pick ``n`` evenly spread points of ``candidates`` (M, D) keeping ``spacing_m``.

    Farthest-point sampling, then :func:`relax`. Raises :class:`SpacingError` when the
    candidates cannot hold ``n`` points; its ``largest_n`` is how many farthest-point sampling
    placed before the gap fell below ``spacing_m``.
    """
    check_count(n)
    check_spacing_value(spacing_m)
    candidates = np.unique(np.asarray(candidates, dtype=np.float64), axis=0)
    if len(candidates) == 0:
        raise ValueError(f"formation {name!r}: the shape is empty (nothing to place drones on)")
    order, gap = farthest_point_order(candidates, n)
    fits = int(np.count_nonzero(gap >= spacing_m))
    if len(order) < n or fits < n:
        picked = candidates[order]
        d, pair = closest_pair(picked)
        raise SpacingError(name, spacing_m, pair, d, fits)
    return relax(candidates[order], candidates, spacing_m)
