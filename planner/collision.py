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
  ``within_m + 2 * (largest box half-diagonal)``, finds every pair whose boxes can be closer
  than ``within_m``.  When drones move fast the broad phase runs on finer time boxes (coarse
  boxes would be huge and pair up everyone).  Candidates are then tested with two lower
  bounds of their distance in the box: the gap between the boxes, and the relative-motion
  bound (closest approach of the two time-linear chords minus both drones' deviations from
  their chords), which prunes drones flying side by side through a transition.
* **Descent.**  Pair-boxes are refined level by level.  One survives only if the gap between
  the two boxes is below ``within_m`` *and* below the pair's closest approach found so far
  (its record): the gap bounds every distance inside the box from below, so nothing that
  could lower a record is ever pruned, and pairs hovering at a steady distance cost nothing
  after their first window.
* **Narrow phase.**  The surviving (pair, interval) leaves are solved exactly, vectorized, and
  each pair keeps its smallest distance (the earliest on ties).

**Parked pairs.**  A pair whose drones are both parked (on the ground, motors off) over an
interval is not scored there: ``parked`` (T, N) marks drone-intervals, and a pair-box whose
drones are both parked throughout it is dropped at every level, so a show's home grid costs
nothing and never shows up as a near miss.  The airborne part stays exact.

The global minimum separation over *all* pairs is the smallest record when any pair came
within ``within_m``; otherwise a second scan with a cutoff just above the smallest sampled
nearest-pair distance (an achieved distance, so the minimum is below it) finds it, exactly.
Memory is O(N * window + pairs found), never an N x N matrix.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from planner.recording import DroneState, Recording

#: Intervals per broad-phase window (a power of two: the time pyramid halves it level by level).
WINDOW_INTERVALS = 64
#: The broad phase works at the coarsest time level whose largest box diameter is at most this
#: many cutoffs (fast drones sweep big boxes: finer time boxes then give fewer candidate pairs).
_SWEEP_PER_CUTOFF = 2.0
#: Slack added to KD-tree radii so that float32 box centres never lose a candidate pair.
_RADIUS_SLACK_M = 1e-3
#: Slack subtracted from the relative-motion bound (it sums float64 terms that round).
_BOUND_SLACK_M = 1e-9


@dataclass
class PairApproaches:
    """Pairs that came closer than ``within_m`` (one row per pair, sorted by ``d_min_m``),
    plus the exact global minimum separation over all pairs.

    Invariants: ``i < j``; ``d_min_m < within_m``; ``d_min_m`` is the continuous minimum of the
    pair's distance over the whole recording (linear motion between samples), reached at time
    ``t_s`` (seconds) where the pair's midpoint was ``place_m`` (metres).
    ``min_separation_m`` is ``inf`` and ``min_pair`` is ``(-1, -1)`` when fewer than two drones
    were ever alive together; ``min_time_s``/``min_place_m`` say when and where it happened.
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


def _chord_deviation(t: np.ndarray, P: np.ndarray, size: int) -> np.ndarray:
    """(boxes, n) largest distance (m) of each drone from its time-linear chord over each box
    of ``size`` intervals of the samples ``P`` (m+1, n, 3) at times ``t`` (m+1,), computed
    in P's dtype (callers add :func:`_rounding_slack_m`).

    Both the path and the chord are linear between samples, so the largest deviation is at
    a sample; a box's end samples lie on its chord."""
    m = P.shape[0] - 1
    starts = range(0, m, size)
    dev = np.empty((len(starts), P.shape[1]), dtype=np.float64)
    for box, k0 in enumerate(starts):
        k1 = min(k0 + size, m)
        frac = ((t[k0:k1 + 1] - t[k0]) / (t[k1] - t[k0]) if t[k1] > t[k0]
                else np.zeros(k1 + 1 - k0)).astype(P.dtype)
        off = P[k0:k1 + 1] - P[k0] - frac[:, None, None] * (P[k1] - P[k0])
        dev[box] = np.sqrt((off ** 2).sum(axis=2).max(axis=0))
    return dev


def _rounding_slack_m(lo: np.ndarray, hi: np.ndarray) -> float:
    """An upper bound on the rounding of chord deviations computed in the dtype of positions
    inside the boxes lo..hi: a few ulps of the largest coordinate."""
    biggest = max(float(np.abs(lo).max(initial=1.0)), float(np.abs(hi).max(initial=1.0)))
    eps = float(np.finfo(lo.dtype).eps) if np.issubdtype(lo.dtype, np.floating) else 0.0
    return 8.0 * eps * biggest


def _boxes(P: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi), each (boxes, n, 3): bounds of samples P (m+1, n, 3) over boxes of ``size``
    intervals (box q spans samples q*size .. min((q+1)*size, m)), as in :func:`_pyramid`."""
    m = P.shape[0] - 1
    spans = [(k0, min(k0 + size, m)) for k0 in range(0, max(m, 1), size)]
    lo = np.stack([P[k0:k1 + 1].min(axis=0) for k0, k1 in spans])
    hi = np.stack([P[k0:k1 + 1].max(axis=0) for k0, k1 in spans])
    return lo, hi


def _parked_boxes(parked: np.ndarray, size: int) -> np.ndarray:
    """(boxes, n) bool: drones parked on every interval of each box of ``size`` intervals of
    ``parked`` (m, n), boxes as in :func:`_boxes`."""
    m = parked.shape[0]
    return np.stack([parked[k0:k0 + size].all(axis=0) for k0 in range(0, max(m, 1), size)])


def _parked_pyramid(parked: np.ndarray) -> list[np.ndarray]:
    """:func:`_parked_boxes` for every level of :func:`_pyramid` (level 0: one per interval)."""
    levels = [parked]
    while parked.shape[0] > 1:
        if parked.shape[0] % 2:
            parked = np.concatenate([parked, parked[-1:]])
        parked = parked[0::2] & parked[1::2]
        levels.append(parked)
    return levels


def _largest_diameter(lo: np.ndarray, hi: np.ndarray) -> float:
    ext = (hi - lo).astype(np.float64)
    return float(np.sqrt((ext ** 2).sum(axis=-1)).max(initial=0.0))


def _box_gap_sq(lo: np.ndarray, hi: np.ndarray, q: np.ndarray, a: np.ndarray,
                b: np.ndarray) -> np.ndarray:
    """Squared distance (m^2, float64) between the boxes of drones a and b in time box q.
    Box bounds are recorded (float32) values; their differences are exact in float64."""
    n = lo.shape[1]
    flat_lo, flat_hi = lo.reshape(-1, 3), hi.reshape(-1, 3)
    ia, ib = q * n + a, q * n + b
    lo_a, hi_a = flat_lo[ia].astype(np.float64), flat_hi[ia].astype(np.float64)
    lo_b, hi_b = flat_lo[ib].astype(np.float64), flat_hi[ib].astype(np.float64)
    g = np.maximum(lo_b - hi_a, lo_a - hi_b)
    np.maximum(g, 0, out=g)
    return g[:, 0] ** 2 + g[:, 1] ** 2 + g[:, 2] ** 2


class _PairRecords:
    """Each pair's closest approach so far (pairs closer than within_m only), kept sorted by
    the pair key ``i * n + j`` so lookups and merges are vectorized binary searches."""

    def __init__(self) -> None:
        self.key = np.zeros(0, dtype=np.int64)
        self.d = np.zeros(0)
        self.t = np.zeros(0)
        self.place = np.zeros((0, 3))

    def lookup(self, key: np.ndarray) -> np.ndarray:
        """The recorded distance of each pair key, inf for pairs not recorded yet."""
        at = np.minimum(np.searchsorted(self.key, key), max(self.key.size - 1, 0))
        hit = self.key[at] == key if self.key.size else np.zeros(key.size, dtype=bool)
        return np.where(hit, self.d[at] if self.key.size else np.inf, np.inf)

    def merge(self, key: np.ndarray, d: np.ndarray, t: np.ndarray, place: np.ndarray) -> None:
        """Take rows (unique keys) that beat the record of their pair or are new pairs."""
        at = np.searchsorted(self.key, key)
        hit = np.zeros(key.size, dtype=bool)
        inside = at < self.key.size
        hit[inside] = self.key[at[inside]] == key[inside]
        better = hit.copy()
        better[hit] = d[hit] < self.d[at[hit]]
        slot = at[better]
        self.d[slot], self.t[slot], self.place[slot] = d[better], t[better], place[better]
        new = ~hit
        self.key = np.insert(self.key, at[new], key[new])
        self.d = np.insert(self.d, at[new], d[new])
        self.t = np.insert(self.t, at[new], t[new])
        self.place = np.insert(self.place, at[new], place[new], axis=0)


class _WindowScan:
    """Finds every (pair, interval) of one window that could beat its pair's record below
    within_m (or set a first one), and solves those exactly.

    ``P`` (m+1, n, 3) positions of the window's drones (global ids ``ids``), ``alive``
    (m+1, n) whether each may be scored on the interval starting at that sample, ``parked``
    (m, n) whether it is parked on that interval (a pair both parked there is not scored)."""

    def __init__(self, t: np.ndarray, P: np.ndarray, alive: np.ndarray, parked: np.ndarray,
                 ids: np.ndarray, n_total: int, records: _PairRecords, within_m: float) -> None:
        self.t, self.P, self.alive, self.ids, self.n_total = t, P, alive, ids, n_total
        self.parked = parked
        self.records, self.within = records, within_m
        self.examined = 0

    def run(self) -> tuple[np.ndarray, ...]:
        """Returns (a, b, q, d, frac) of the leaves solved (window-local drone and interval
        ids); ``self.P``, ``self.ids`` and ``self.alive`` are narrowed to the drones used."""
        P = self.P
        m = P.shape[0] - 1
        level = max(m - 1, 0).bit_length()  # the top: one box for the whole window
        lo, hi = _boxes(P, 1 << level)
        self.slack_m = _rounding_slack_m(lo, hi)
        budget = _SWEEP_PER_CUTOFF * self.within
        diameter = _largest_diameter(lo, hi)
        while level > 0 and diameter > budget:
            # halving a box about halves its diameter: jump to the level that should fit
            level = max(0, level - max(1, int(np.ceil(np.log2(diameter / budget)))))
            lo, hi = _boxes(P, 1 << level)
            diameter = _largest_diameter(lo, hi)
        parts = [self._broad(lo[q], hi[q]) for q in range(lo.shape[0])]
        q = np.concatenate([np.full(p[0].size, k, dtype=np.intp) for k, p in enumerate(parts)])
        a = np.concatenate([p[0] for p in parts])
        b = np.concatenate([p[1] for p in parts])
        parked = _parked_boxes(self.parked, 1 << level)
        keep = self._worth(_box_gap_sq(lo, hi, q, a, b), a, b) & ~(parked[q, a] & parked[q, b])
        a, b, q = a[keep], b[keep], q[keep]
        if level > 0 and a.size:
            a, b, q = self._chord_filter(a, b, q, level)
        if a.size == 0:
            return self._empty()
        # Only the drones still in play need the finer boxes.
        drones = np.unique(np.concatenate([a, b]))
        remap = np.zeros(P.shape[1], dtype=np.intp)
        remap[drones] = np.arange(drones.size)
        self.ids, self.alive, self.P = self.ids[drones], self.alive[:, drones], P[:, drones]
        self.parked = self.parked[:, drones]
        return self._descend(_pyramid(self.P), level, (remap[a], remap[b], q))

    def _broad(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Candidate pairs (a < b) of one time box, boxes (n, 3): a KD-tree on the centres
        (boxes closer than within_m have centres closer than within_m + both half-diagonals).
        A Chebyshev query with per-axis reach would be tighter, but cKDTree runs those about
        four times slower than this Euclidean one."""
        centre = 0.5 * (lo + hi)
        half = 0.5 * np.sqrt(np.einsum("ij,ij->i", hi - lo, hi - lo))
        radius = self.within + 2.0 * float(half.max()) + _RADIUS_SLACK_M
        pairs = cKDTree(centre).query_pairs(radius, output_type="ndarray")
        return pairs[:, 0].astype(np.intp), pairs[:, 1].astype(np.intp)

    def _worth(self, gap_sq: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Whether pair-boxes with these squared gaps may hold a new record of their pair
        below within_m (the gap bounds every distance in the box from below)."""
        keep = gap_sq < self.within ** 2
        if keep.any():
            key = self.ids[a[keep]].astype(np.int64) * self.n_total + self.ids[b[keep]]
            keep[keep] = gap_sq[keep] < self.records.lookup(key) ** 2
        return keep

    def _chord_filter(self, a: np.ndarray, b: np.ndarray, q: np.ndarray,
                      level: int) -> tuple[np.ndarray, ...]:
        """Keep the pair-boxes (a, b, q) of this level whose relative-motion bound may beat
        within_m and the pair's record.

        Over a box each drone follows its time-linear chord (first to last sample) up to a
        deviation ``dev``, so the pair's distance is at least the chords' closest approach
        minus both deviations.  Drones flying side by side (a formation transition) have
        overlapping boxes but far-apart chords: this bound prunes them where box gaps cannot.
        """
        size = 1 << level
        m = self.P.shape[0] - 1
        first, last = q * size, np.minimum(q * size + size, m)
        P = self.P
        chord_min, _ = segment_closest_approach(
            P[first, a].astype(np.float64), P[last, a].astype(np.float64),
            P[first, b].astype(np.float64), P[last, b].astype(np.float64))
        dev = _chord_deviation(self.t, P, size) + self.slack_m
        bound = chord_min - dev[q, a] - dev[q, b] - _BOUND_SLACK_M
        keep = self._worth(np.maximum(bound, 0.0) ** 2, a, b)
        return a[keep], b[keep], q[keep]

    def _descend(self, levels, level, nodes) -> tuple[np.ndarray, ...]:
        """Refine pair-boxes (already tested at ``level``) down to single intervals, then
        solve those."""
        a, b, q = nodes
        parked_levels = _parked_pyramid(self.parked)
        while level > 0 and a.size:
            n_child = levels[level - 1][0].shape[0]
            a, b = np.repeat(a, 2), np.repeat(b, 2)
            q = (np.repeat(q, 2) << 1) + np.tile(np.array([0, 1], dtype=np.intp), q.size)
            valid = q < n_child
            a, b, q = a[valid], b[valid], q[valid]
            level -= 1
            lo, hi = levels[level]
            parked = parked_levels[level]
            keep = (self._worth(_box_gap_sq(lo, hi, q, a, b), a, b)
                    & ~(parked[q, a] & parked[q, b]))
            a, b, q = a[keep], b[keep], q[keep]
        # (parked pairs were dropped at every level above, down to single intervals)
        both_alive = self.alive[q, a] & self.alive[q, b]
        a, b, q = a[both_alive], b[both_alive], q[both_alive]
        self.examined += int(a.size)
        P = self.P
        d, frac = segment_closest_approach(
            P[q, a].astype(np.float64), P[q + 1, a].astype(np.float64),
            P[q, b].astype(np.float64), P[q + 1, b].astype(np.float64))
        return a, b, q, d, frac

    def _empty(self) -> tuple[np.ndarray, ...]:
        e = np.zeros(0, dtype=np.intp)
        return e, e, e, np.zeros(0), np.zeros(0)


def _sampled_min_separation(pos: np.ndarray, alive: np.ndarray, parked: np.ndarray,
                            every: int) -> float:
    """Smallest distance of a scored pair (see :func:`pairwise_closest_approach`) at the
    first frame of each run of ``every`` frames that starts an interval with a scored pair (an
    achieved distance, so an upper bound of the continuous minimum); inf if there is none."""
    alive, parked = alive[:-1], parked[:-1]
    has_pair = (alive.sum(axis=1) >= 2) & (alive & ~parked).any(axis=1)
    frames = np.flatnonzero(has_pair)
    frames = frames[np.unique(frames // every, return_index=True)[1]]
    best = np.inf
    for k in frames.tolist():
        p = pos[k, alive[k]].astype(np.float64)
        moving = ~parked[k, alive[k]]
        best = min(best, float(cKDTree(p).query(p[moving], k=2)[0][:, 1].min()))
    return best


def _first_minimum_per_pair(key: np.ndarray, d: np.ndarray, t: np.ndarray,
                            place: np.ndarray) -> tuple[np.ndarray, ...]:
    """For every pair key, the row with the smallest distance (the earliest on ties)."""
    order = np.lexsort((t, d, key))
    key = key[order]
    first = np.ones(key.size, dtype=bool)
    first[1:] = key[1:] != key[:-1]
    pick = order[first]
    return key[first], d[pick], t[pick], place[pick]


def pairwise_closest_approach(
    t: np.ndarray, pos: np.ndarray, within_m: float, alive: np.ndarray | None = None,
    parked: np.ndarray | None = None,
) -> PairApproaches:
    """Every pair of drones that came closer than ``within_m`` metres, exactly.

    ``t`` (T,) seconds, strictly increasing; ``pos`` (T, N, 3) metres (float32 or float64 are
    used as they are, anything else becomes float64);
    ``alive`` (T, N) bool or None (all alive): interval ``[t[k], t[k+1]]`` of a pair is scored
    only when both drones are alive at ``t[k]`` (a crash is scored; the wreck afterwards is not);
    ``parked`` (T, N) bool or None (nobody): interval ``k`` of a pair is not scored when both
    drones are parked on it (``parked[k]``; see :func:`parked_mask`), since two drones standing
    on the ground with their motors off cannot collide.
    """
    t = np.asarray(t, dtype=np.float64)
    pos = np.asarray(pos)
    if not np.issubdtype(pos.dtype, np.floating):
        pos = pos.astype(np.float64)
    if pos.ndim != 3 or pos.shape[2] != 3 or pos.shape[0] != t.shape[0]:
        raise ValueError(f"pos must have shape (T, N, 3) with T={t.shape[0]}, got {pos.shape}")
    if not within_m > 0:
        raise ValueError(f"within_m must be positive, got {within_m}")
    n_samples, n = pos.shape[:2]
    alive = np.ones((n_samples, n), dtype=bool) if alive is None else np.asarray(alive, bool)
    if alive.shape != (n_samples, n):
        raise ValueError(f"alive must have shape {(n_samples, n)}, got {alive.shape}")
    parked = np.zeros((n_samples, n), dtype=bool) if parked is None else np.asarray(parked, bool)
    if parked.shape != (n_samples, n):
        raise ValueError(f"parked must have shape {(n_samples, n)}, got {parked.shape}")
    if n_samples == 1:  # a single sample: one interval of zero length
        t, pos = np.array([t[0], t[0]]), np.repeat(pos, 2, axis=0)
        alive, parked = np.repeat(alive, 2, axis=0), np.repeat(parked, 2, axis=0)
        n_samples = 2
    global_min = (np.inf, (-1, -1), np.nan, np.full(3, np.nan))
    records, examined = _scan(t, pos, alive, parked, within_m)
    if records.key.size == 0:
        # Nobody came within within_m: one more pass, with a cutoff just above the smallest
        # sampled nearest-pair distance, finds the global minimum exactly.
        bound = _sampled_min_separation(pos, alive, parked, WINDOW_INTERVALS)
        if np.isfinite(bound):
            deeper, more = _scan(t, pos, alive, parked, bound * (1 + 1e-9) + 1e-12)
            examined += more
            if deeper.key.size:
                k = int(np.argmin(deeper.d))
                global_min = (float(deeper.d[k]), divmod(int(deeper.key[k]), n),
                              float(deeper.t[k]), deeper.place[k])
    else:
        k = int(np.argmin(records.d))
        global_min = (float(records.d[k]), divmod(int(records.key[k]), n), float(records.t[k]),
                      records.place[k])
    order = np.argsort(records.d, kind="stable")
    key = records.key[order]
    d_glob, pair, t_glob, place_glob = global_min
    return PairApproaches(
        i=(key // n).astype(np.intp), j=(key % n).astype(np.intp), d_min_m=records.d[order],
        t_s=records.t[order], place_m=records.place[order], pairs_examined=examined,
        min_separation_m=d_glob, min_pair=(int(pair[0]), int(pair[1])), min_time_s=t_glob,
        min_place_m=np.asarray(place_glob, dtype=np.float64), within_m=float(within_m))


def _scan(t: np.ndarray, pos: np.ndarray, alive: np.ndarray, parked: np.ndarray,
          within_m: float) -> tuple[_PairRecords, int]:
    """Every pair's exact closest approach below within_m, window by window; also returns
    the number of narrow-phase pair-intervals solved."""
    n_samples, n = pos.shape[:2]
    records = _PairRecords()
    examined = 0
    for k0 in range(0, n_samples - 1, WINDOW_INTERVALS):
        k1 = min(k0 + WINDOW_INTERVALS, n_samples - 1)
        any_alive = alive[k0:k1].any(axis=0)
        if any_alive.all():
            active, P = np.arange(n), pos[k0:k1 + 1]
        else:
            active = np.flatnonzero(any_alive)
            P = pos[k0:k1 + 1, active]
        win_parked = parked[k0:k1, active]
        if active.size < 2 or win_parked.all():
            continue
        win_alive = np.zeros((k1 + 1 - k0, active.size), dtype=bool)
        win_alive[:-1] = alive[k0:k1, active]
        scan = _WindowScan(t[k0:k1 + 1], P, win_alive, win_parked, active, n, records, within_m)
        a, b, q, d, frac = scan.run()
        examined += scan.examined
        near = d < within_m
        if not near.any():
            continue
        a, b, q, d, frac = a[near], b[near], q[near], d[near], frac[near]
        Pw = scan.P
        t_hit = t[k0 + q] + frac * (t[k0 + q + 1] - t[k0 + q])
        pa = Pw[q, a] + frac[:, None] * (Pw[q + 1, a] - Pw[q, a])
        pb = Pw[q, b] + frac[:, None] * (Pw[q + 1, b] - Pw[q, b])
        place = 0.5 * (pa.astype(np.float64) + pb.astype(np.float64))
        key = scan.ids[a].astype(np.int64) * n + scan.ids[b]
        records.merge(*_first_minimum_per_pair(key, d, t_hit, place))
    return records, examined


def alive_mask(recording: Recording) -> np.ndarray:
    """(T, N) bool: True while a drone is not CRASHED."""
    return recording.state != DroneState.CRASHED


def parked_mask(recording: Recording) -> np.ndarray:
    """(T, N) bool: True on the intervals a drone stands on the ground with its motors off
    (LANDED at both ends; the last sample: LANDED there)."""
    landed = recording.state == DroneState.LANDED
    parked = landed.copy()
    parked[:-1] &= landed[1:]
    return parked


def closest_approach(recording: Recording, within_m: float) -> PairApproaches:
    """:func:`pairwise_closest_approach` on a recording; crashed drones drop out after the
    crash, and pairs of parked drones (both LANDED) are not scored."""
    return pairwise_closest_approach(recording.t, recording.pos, within_m, alive_mask(recording),
                                     parked_mask(recording))


def min_separation_timeline(t: np.ndarray, pos: np.ndarray, samples: np.ndarray | None = None,
                            alive: np.ndarray | None = None,
                            parked: np.ndarray | None = None) -> np.ndarray:
    """Nearest-pair distance (metres) at each sample (or at the sample indices ``samples``)
    among the alive drones, leaving out pairs both ``parked`` there (as
    :func:`pairwise_closest_approach` does); ``inf`` where no pair is left.  ``t`` (T,) is
    accepted for symmetry with the other functions (the value is per sample).

    One KD-tree per frame, searched with ``query_pairs`` at a radius guessed from the previous
    frame (doubled until a pair is found), which is exact and much cheaper than k-NN queries."""
    pos = np.asarray(pos)
    if np.asarray(t).shape[0] != pos.shape[0]:
        raise ValueError(f"t has {np.asarray(t).shape[0]} samples but pos has {pos.shape[0]}")
    idx = np.arange(pos.shape[0]) if samples is None else np.asarray(samples, dtype=np.intp)
    out = np.full(idx.size, np.inf)
    guess = 1.0
    for row, k in enumerate(idx):
        here = np.ones(pos.shape[1], dtype=bool) if alive is None else alive[k]
        p = pos[k, here].astype(np.float64)
        still = np.zeros(p.shape[0], dtype=bool) if parked is None else parked[k, here]
        if p.shape[0] < 2 or still.all():
            continue
        tree = cKDTree(p)
        while True:
            pairs = tree.query_pairs(guess, output_type="ndarray")
            pairs = pairs[~(still[pairs[:, 0]] & still[pairs[:, 1]])]
            if len(pairs):
                break
            guess *= 2.0
        out[row] = float(np.sqrt(((p[pairs[:, 0]] - p[pairs[:, 1]]) ** 2).sum(axis=1)).min())
        guess = max(1.25 * out[row], 1e-6)
    return out
