"""Exact continuous closest approach between the drones of a recorded (or sampled) show.

Between two samples every drone moves in a straight line at constant velocity (the Recording
contract), so for a pair (i, j) on one interval of length dt the relative position is
``r(tau) = dp + dv * tau`` and its minimum over ``tau in [0, dt]`` has a closed form
(:func:`segment_closest_approach`).  Doing that for every pair and interval is O(N^2 T); this
module gets the same answer far below that:

* **Windows.**  Time is cut into windows of :data:`WINDOW_INTERVALS` intervals.  In each window
  every drone's positions span an axis-aligned box; the boxes of the window's halves,
  quarters, ... down to single intervals form a pyramid (a bounding-volume hierarchy in time).
* **Broad phase.**  A ``cKDTree.query_pairs`` over the box centres, radius
  ``cutoff + 2 * (largest box half-diagonal)``, finds every pair whose boxes can be closer than
  the cutoff.  When drones move fast the window is first split (coarser boxes would be huge).
* **Descent.**  Pair-boxes are refined level by level; a pair-box survives only if the gap
  between the two boxes is below the cutoff.  The gap is a lower bound of the true distance,
  so nothing closer than the cutoff is ever pruned.
* **Narrow phase.**  The surviving (pair, interval) leaves are solved exactly, vectorized.

The cutoff is ``max(within_m, best)`` where ``best`` is the smallest distance seen so far
(sample distances found on the way tighten it), so the global minimum separation over *all*
pairs is exact too, even when no pair comes within ``within_m``.  Memory is O(N * window), never
an N x N matrix.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from planner.recording import DroneState, Recording

#: Intervals per broad-phase window (a power of two: the time pyramid halves it level by level).
WINDOW_INTERVALS = 32
#: The broad phase works at the coarsest time level whose largest box diameter is at most this
#: many cutoffs (fast drones sweep big boxes: finer time boxes then give fewer candidate pairs).
_SWEEP_PER_CUTOFF = 1.0
#: Slack added to KD-tree radii so that float32 box centres never lose a candidate pair.
_RADIUS_SLACK_M = 1e-3


@dataclass
class PairApproaches:
    """Pairs that came closer than ``within_m`` (one row per pair, sorted by ``d_min_m``),
    plus the exact global minimum separation over all pairs.

    Invariants: ``i < j``; ``d_min_m < within_m``; ``d_min_m`` is the continuous minimum of the
    pair's distance over the whole recording (linear motion between samples), reached at time
    ``t_s`` (seconds) where the pair's midpoint was ``place_m`` (metres).
    ``min_separation_m`` is ``inf`` and ``min_pair`` is ``(-1, -1)`` when fewer than two drones
    were ever alive together.  ``interval_min_m[k]`` is the smallest distance of any pair during
    interval ``[t[k], t[k+1]]`` when that is below ``within_m``, ``inf`` otherwise.
    """

    i: np.ndarray
    j: np.ndarray
    d_min_m: np.ndarray
    t_s: np.ndarray
    place_m: np.ndarray
    pairs_examined: int
    min_separation_m: float
    min_pair: tuple[int, int]
    min_time_s: float
    min_place_m: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    interval_min_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    within_m: float = 0.0

    def __len__(self) -> int:
        return int(self.i.shape[0])


def segment_closest_approach(
    a0: np.ndarray, a1: np.ndarray, b0: np.ndarray, b1: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Minimum distance between two points moving linearly from a0->a1 and b0->b1 over the
    same interval.  Arrays (..., 3) in metres, float64.  Returns ``(d_m, frac)``: the distance
    and where in the interval (0..1) it is reached (0 when the relative motion is zero)."""
    r0 = a0 - b0
    dr = (a1 - b1) - r0
    dr2 = np.einsum("...k,...k->...", dr, dr)
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = np.where(dr2 > 0.0, -np.einsum("...k,...k->...", r0, dr) / dr2, 0.0)
    frac = np.clip(frac, 0.0, 1.0)
    r = r0 + frac[..., None] * dr
    return np.sqrt(np.einsum("...k,...k->...", r, r)), frac


class _Best:
    """The smallest distance found so far, with its pair, time and place (global drone ids)."""

    def __init__(self) -> None:
        self.d = np.inf
        self.pair = (-1, -1)
        self.t = np.nan
        self.place = np.full(3, np.nan)

    def offer(self, d: np.ndarray, i: np.ndarray, j: np.ndarray, t: np.ndarray,
              place: np.ndarray) -> None:
        if d.size == 0:
            return
        k = int(np.argmin(d))
        if d[k] < self.d:
            self.d = float(d[k])
            self.pair = (int(i[k]), int(j[k]))
            self.t = float(t[k])
            self.place = np.asarray(place[k], dtype=np.float64)


def _pyramid(P: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """Boxes (lo, hi) per time level for samples ``P (m+1, n, 3)``: level 0 has one box per
    interval (m of them), each next level merges pairs of boxes, the last level has one box."""
    lo, hi = np.minimum(P[:-1], P[1:]), np.maximum(P[:-1], P[1:])
    levels = [(lo, hi)]
    while lo.shape[0] > 1:
        if lo.shape[0] % 2:
            lo = np.concatenate([lo, lo[-1:]])
            hi = np.concatenate([hi, hi[-1:]])
        lo = np.minimum(lo[0::2], lo[1::2])
        hi = np.maximum(hi[0::2], hi[1::2])
        levels.append((lo, hi))
    return levels


def _box_gap(lo: np.ndarray, hi: np.ndarray, q: np.ndarray, a: np.ndarray,
             b: np.ndarray) -> np.ndarray:
    """Distance (float64, metres) between the boxes of drones a and b in time box q."""
    lo_a, hi_a = lo[q, a].astype(np.float64), hi[q, a].astype(np.float64)
    lo_b, hi_b = lo[q, b].astype(np.float64), hi[q, b].astype(np.float64)
    g = np.maximum(0.0, np.maximum(lo_b - hi_a, lo_a - hi_b))
    return np.sqrt(np.einsum("ij,ij->i", g, g))


class _WindowScan:
    """Finds every (pair, interval) of one window closer than the cutoff and solves it exactly."""

    def __init__(self, t: np.ndarray, P: np.ndarray, alive: np.ndarray, ids: np.ndarray,
                 best: _Best, within_m: float) -> None:
        self.t, self.P, self.alive, self.ids = t, P, alive, ids
        self.best, self.within = best, within_m
        self.examined = 0

    def cutoff(self) -> float:
        return max(self.within, self.best.d)

    def run(self) -> tuple[np.ndarray, ...]:
        """Returns (a, b, q, d, frac) of the leaves examined (local drone and interval ids)."""
        P = self.P
        lo_top, hi_top = P.min(axis=0), P.max(axis=0)
        ext = hi_top - lo_top
        diameter = np.sqrt(np.einsum("ij,ij->i", ext, ext)).max()
        if diameter <= _SWEEP_PER_CUTOFF * self.cutoff() or P.shape[0] == 2:
            a, b = self._broad(lo_top, hi_top)
            if a.size == 0:
                return self._empty()
            drones = np.unique(np.concatenate([a, b]))
            remap = np.zeros(P.shape[1], dtype=np.intp)
            remap[drones] = np.arange(drones.size)
            levels = _pyramid(P[:, drones])
            nodes = (remap[a], remap[b], np.zeros(a.size, dtype=np.intp))
            self.ids, self.alive, self.P = self.ids[drones], self.alive[:, drones], P[:, drones]
            return self._descend(levels, len(levels) - 1, nodes)
        levels = _pyramid(P)
        level = self._broad_level(levels)
        lo, hi = levels[level]
        parts = [self._broad(lo[q], hi[q]) for q in range(lo.shape[0])]
        q = np.concatenate([np.full(p[0].size, k, dtype=np.intp) for k, p in enumerate(parts)])
        a = np.concatenate([p[0] for p in parts])
        b = np.concatenate([p[1] for p in parts])
        return self._descend(levels, level, (a, b, q))

    def _broad_level(self, levels: list[tuple[np.ndarray, np.ndarray]]) -> int:
        """The coarsest level whose largest box diameter fits the sweep budget (0 if none)."""
        for level in range(len(levels) - 1, 0, -1):
            lo, hi = levels[level]
            ext = hi - lo
            if np.sqrt(np.einsum("...k,...k->...", ext, ext)).max() <= (
                    _SWEEP_PER_CUTOFF * self.cutoff()):
                return level
        return 0

    def _broad(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Candidate pairs (a < b) of one time box, boxes (n, 3): KD-tree on centres."""
        centre = 0.5 * (lo + hi)
        half = 0.5 * np.sqrt(np.einsum("ij,ij->i", hi - lo, hi - lo))
        radius = self.cutoff() + 2.0 * float(half.max()) + _RADIUS_SLACK_M
        pairs = cKDTree(centre).query_pairs(radius, output_type="ndarray")
        return pairs[:, 0].astype(np.intp), pairs[:, 1].astype(np.intp)

    def _descend(self, levels, level, nodes) -> tuple[np.ndarray, ...]:
        a, b, q = nodes
        while True:
            lo, hi = levels[level]
            self._tighten(a, b, q << level)
            keep = _box_gap(lo, hi, q, a, b) < self.cutoff()
            a, b, q = a[keep], b[keep], q[keep]
            if level == 0 or a.size == 0:
                break
            n_child = levels[level - 1][0].shape[0]
            a, b = np.repeat(a, 2), np.repeat(b, 2)
            q = (np.repeat(q, 2) << 1) + np.tile(np.array([0, 1], dtype=np.intp), q.size)
            valid = q < n_child
            a, b, q = a[valid], b[valid], q[valid]
            level -= 1
        both_alive = self.alive[q, a] & self.alive[q, b]
        a, b, q = a[both_alive], b[both_alive], q[both_alive]
        self.examined += int(a.size)
        P = self.P
        d, frac = segment_closest_approach(
            P[q, a].astype(np.float64), P[q + 1, a].astype(np.float64),
            P[q, b].astype(np.float64), P[q + 1, b].astype(np.float64))
        return a, b, q, d, frac

    def _tighten(self, a: np.ndarray, b: np.ndarray, sample: np.ndarray) -> None:
        """Offer the pair distances at the nodes' first samples to the running best (they are
        achieved distances, so they bound the minimum from above and sharpen the pruning)."""
        ok = self.alive[sample, a] & self.alive[sample, b]
        a, b, sample = a[ok], b[ok], sample[ok]
        pa, pb = self.P[sample, a].astype(np.float64), self.P[sample, b].astype(np.float64)
        d = np.sqrt(np.einsum("ij,ij->i", pa - pb, pa - pb))
        self.best.offer(d, self.ids[a], self.ids[b], self.t[sample], 0.5 * (pa + pb))

    def _empty(self) -> tuple[np.ndarray, ...]:
        e = np.zeros(0, dtype=np.intp)
        return e, e, e, np.zeros(0), np.zeros(0)


def _nearest_pair_at(t_s: float, p: np.ndarray, ids: np.ndarray, best: _Best) -> None:
    """Offer the nearest pair among positions p (n, 3) at one sample to ``best``."""
    if p.shape[0] < 2:
        return
    p = p.astype(np.float64)
    d, nn = cKDTree(p).query(p, k=2)
    k = int(np.argmin(d[:, 1]))
    i, j = sorted((k, int(nn[k, 1])))
    best.offer(d[k:k + 1, 1], ids[i:i + 1], ids[j:j + 1], np.array([t_s]),
               0.5 * (p[i] + p[j])[None])


def _reduce_per_pair(key: np.ndarray, d: np.ndarray, *rest: np.ndarray) -> tuple[np.ndarray, ...]:
    """Keep, for every pair key, the row with the smallest distance."""
    order = np.lexsort((d, key))
    key = key[order]
    first = np.ones(key.size, dtype=bool)
    first[1:] = key[1:] != key[:-1]
    pick = order[first]
    return (key[first], d[pick], *(r[pick] for r in rest))


def pairwise_closest_approach(
    t: np.ndarray, pos: np.ndarray, within_m: float, alive: np.ndarray | None = None
) -> PairApproaches:
    """Every pair of drones that came closer than ``within_m`` metres, exactly.

    ``t`` (T,) seconds, strictly increasing; ``pos`` (T, N, 3) metres (float32 or float64);
    ``alive`` (T, N) bool or None (all alive): interval ``[t[k], t[k+1]]`` of a pair is scored
    only when both drones are alive at ``t[k]`` (a crash is scored; the wreck afterwards is not).
    """
    t = np.asarray(t, dtype=np.float64)
    pos = np.asarray(pos)
    if pos.ndim != 3 or pos.shape[2] != 3 or pos.shape[0] != t.shape[0]:
        raise ValueError(f"pos must have shape (T, N, 3) with T={t.shape[0]}, got {pos.shape}")
    if not within_m > 0:
        raise ValueError(f"within_m must be positive, got {within_m}")
    n_samples, n = pos.shape[:2]
    alive = np.ones((n_samples, n), dtype=bool) if alive is None else np.asarray(alive, bool)
    if alive.shape != (n_samples, n):
        raise ValueError(f"alive must have shape {(n_samples, n)}, got {alive.shape}")
    if n_samples == 1:  # a single sample: one interval of zero length
        t, pos, alive = np.array([t[0], t[0]]), np.repeat(pos, 2, axis=0), np.repeat(alive, 2, 0)
        n_samples = 2
    interval_min = np.full(n_samples - 1, np.inf)
    best = _Best()
    found: list[tuple[np.ndarray, ...]] = []
    examined = 0
    for k0 in range(0, n_samples - 1, WINDOW_INTERVALS):
        k1 = min(k0 + WINDOW_INTERVALS, n_samples - 1)
        active = np.flatnonzero(alive[k0:k1].any(axis=0))
        if active.size < 2:
            continue
        P = pos[k0:k1 + 1, active]
        win_alive = np.zeros((k1 + 1 - k0, active.size), dtype=bool)
        win_alive[:-1] = alive[k0:k1, active]
        if not np.isfinite(best.d):
            now = np.flatnonzero(win_alive[0])
            _nearest_pair_at(t[k0], P[0, now], active[now], best)
        scan = _WindowScan(t[k0:k1 + 1], P, win_alive, active, best, within_m)
        a, b, q, d, frac = scan.run()
        examined += scan.examined
        ids, Pw = scan.ids, scan.P
        gi, gj = ids[a], ids[b]
        t_hit = t[k0 + q] + frac * (t[k0 + q + 1] - t[k0 + q])
        pa = Pw[q, a] + frac[:, None] * (Pw[q + 1, a] - Pw[q, a])
        pb = Pw[q, b] + frac[:, None] * (Pw[q + 1, b] - Pw[q, b])
        place = 0.5 * (pa.astype(np.float64) + pb.astype(np.float64))
        best.offer(d, gi, gj, t_hit, place)
        near = d < within_m
        if near.any():
            np.minimum.at(interval_min, k0 + q[near], d[near])
            found.append(_reduce_per_pair(gi[near].astype(np.int64) * n + gj[near], d[near],
                                          t_hit[near], place[near]))
    if found:
        key, d_min, t_min, place_min = _reduce_per_pair(
            *(np.concatenate([f[c] for f in found]) for c in range(4)))
        order = np.argsort(d_min, kind="stable")
        key, d_min, t_min, place_min = key[order], d_min[order], t_min[order], place_min[order]
    else:
        key, d_min, t_min, place_min = (np.zeros(0, np.int64), np.zeros(0), np.zeros(0),
                                        np.zeros((0, 3)))
    return PairApproaches(
        i=(key // n).astype(np.intp), j=(key % n).astype(np.intp), d_min_m=d_min, t_s=t_min,
        place_m=place_min, pairs_examined=examined, min_separation_m=best.d,
        min_pair=best.pair, min_time_s=best.t, min_place_m=best.place,
        interval_min_m=interval_min, within_m=float(within_m))


def alive_mask(recording: Recording) -> np.ndarray:
    """(T, N) bool: True while a drone is not CRASHED."""
    return recording.state != DroneState.CRASHED


def closest_approach(recording: Recording, within_m: float) -> PairApproaches:
    """:func:`pairwise_closest_approach` on a recording; crashed drones drop out after the crash."""
    return pairwise_closest_approach(recording.t, recording.pos, within_m, alive_mask(recording))


def min_separation_timeline(t: np.ndarray, pos: np.ndarray, samples: np.ndarray | None = None,
                            alive: np.ndarray | None = None) -> np.ndarray:
    """Nearest-pair distance (metres) at each sample (or at the sample indices ``samples``),
    by a KD-tree per frame over the alive drones; ``inf`` where fewer than two are alive."""
    pos = np.asarray(pos)
    idx = np.arange(pos.shape[0]) if samples is None else np.asarray(samples, dtype=np.intp)
    out = np.full(idx.size, np.inf)
    for row, k in enumerate(idx):
        p = pos[k] if alive is None else pos[k, alive[k]]
        if p.shape[0] >= 2:
            p = p.astype(np.float64)
            out[row] = cKDTree(p).query(p, k=2)[0][:, 1].min()
    return out
