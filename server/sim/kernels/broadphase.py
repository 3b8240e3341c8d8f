"""The collider's broad phase: a cell list of reference points, the per-step stray test, and
the per-step candidate filter with the exact first-contact test (see
:mod:`server.sim.collisions` for how they fit together).

Units are metres. Point sets are (3, N) float64 rows, C-contiguous (the fleets' layout). Pair
lists are (k, 2) intp arrays with ``i < j`` in each row; :func:`pairs_within` returns them in
no particular order (the same for the same input).

Cell list (:func:`pairs_within`): the points are binned into cubic cells of edge
``CELL_MARGIN`` times the query radius, so two points within the radius lie in the same or
adjacent cells. A cell's key is its linear index in the grid bounding the points (x fastest;
each axis starts at cell 1 and has a spare cell at both ends, so a neighbour's key never wraps
into another row), and the points are sorted by key with an LSD radix sort: time and memory
are O(N) however far apart the points are (a wide geofence, wrecks on the ground). Each axis
is clamped to ``CELLS_PER_AXIS`` cells, which keeps the keys exact (below 2^63); the clamp is
monotone and never moves two points apart, so points beyond it (absurdly far away) only share
cells, which costs time, never a pair. Then one pass over the sorted points: each looks at the
later points of its own cell and at the 13 cells of a half shell, five runs of consecutive
keys (the next cell in its own row, and three cells in each of four rows), each found by a
cursor that only moves forward; every pair is examined once. All points in one cell is just
the quadratic case. Points with a non-finite coordinate have no pairs.

Invariants the collider relies on: :func:`pairs_within` returns exactly the pairs whose
squared distance, computed as ``dx*dx + dy*dy + dz*dz``, is ``<= radius**2``; :func:`touching`
computes the first contact with the same floating-point operations in the same order as
:func:`server.sim.collisions.first_contact`, so its fractions are bit-identical to it.
"""

from __future__ import annotations

import math

import numpy as np

from server.sim.kernels.jit import kernel

#: cells per axis at most (keys stay below 2^63 with the padding)
CELLS_PER_AXIS = 1 << 20
#: the cell edge over the query radius: the margin keeps rounding in the cell coordinate (below
#: 1e-9 cells up to the clamp) from putting two points within the radius two cells apart
CELL_MARGIN = 1.001
#: the half shell's other rows (dy, dz), scanned for dx in -1..1 (the own row, dy = dz = 0, is
#: scanned for the own cell's later points and dx = +1)
_ROWS = np.array([[1, 0], [-1, 1], [0, 1], [1, 1]], dtype=np.int64)
#: radix sort of the cell keys: bits per pass at most
_DIGIT_BITS = 11


@kernel
def _cell(v: float, low: float, inv_h: float) -> int:
    """The cell index (from 1) of coordinate ``v`` along an axis starting at ``low``."""
    cell = np.floor((v - low) * inv_h)
    return 1 + np.int64(cell if cell < CELLS_PER_AXIS else CELLS_PER_AXIS)  # NaN: the last


@kernel(allocates=True)
def _cell_keys(points: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, int, int]:
    """The cell key (m,) and drone id (m,) of each point with finite coordinates, and the key
    strides along y and z (the grid's padded size along x, and along x times y)."""
    n = points.shape[1]
    lx = ly = lz = np.inf
    hx = hy = hz = -np.inf
    m = 0
    for i in range(n):
        x, y, z = points[0, i], points[1, i], points[2, i]
        if x - x == 0.0 and y - y == 0.0 and z - z == 0.0:
            lx, ly, lz = min(lx, x), min(ly, y), min(lz, z)
            hx, hy, hz = max(hx, x), max(hy, y), max(hz, z)
            m += 1
    inv_h = 1.0 / h
    stride_y = _cell(hx, lx, inv_h) + 2 if m else 0  # the highest cell is the highest point's
    stride_z = stride_y * (_cell(hy, ly, inv_h) + 2 if m else 0)
    keys = np.empty(m, dtype=np.int64)
    ids = np.empty(m, dtype=np.intp)
    k = 0
    for i in range(n):
        x, y, z = points[0, i], points[1, i], points[2, i]
        if x - x == 0.0 and y - y == 0.0 and z - z == 0.0:
            keys[k] = (_cell(x, lx, inv_h) + stride_y * _cell(y, ly, inv_h)
                       + stride_z * _cell(z, lz, inv_h))
            ids[k] = i
            k += 1
    return keys, ids, stride_y, stride_z


@kernel(allocates=True)
def _sort_by_key(keys: np.ndarray, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The keys (m,), all >= 0, sorted, and the ids (m,) in the same order: a stable LSD
    radix sort of the keys less the lowest, in as few passes of at most ``_DIGIT_BITS`` bits
    as their range needs (two for a show's grid of cells), the bits shared out evenly."""
    m = keys.size
    low = keys.min() if m else 0
    span = keys.max() - low if m else 0
    span_bits = 0
    while (span >> span_bits) > 0:
        span_bits += 1
    passes = (span_bits + _DIGIT_BITS - 1) // _DIGIT_BITS
    width = (span_bits + passes - 1) // passes if passes else 0
    digit_mask = (1 << width) - 1
    keys, ids = keys - low, ids.copy()
    spare_keys, spare_ids = np.empty_like(keys), np.empty_like(ids)
    start = np.empty(digit_mask + 2, dtype=np.intp)
    for shift in range(0, passes * width, max(width, 1)):
        start[:] = 0
        for p in range(m):
            start[((keys[p] >> shift) & digit_mask) + 1] += 1
        for d in range(digit_mask + 1):
            start[d + 1] += start[d]
        for p in range(m):
            d = (keys[p] >> shift) & digit_mask
            spare_keys[start[d]] = keys[p]
            spare_ids[start[d]] = ids[p]
            start[d] += 1
        keys, spare_keys = spare_keys, keys
        ids, spare_ids = spare_ids, ids
    return keys + low, ids


@kernel
def _sweep(skey: np.ndarray, spos: np.ndarray, sid: np.ndarray, row_low: np.ndarray,
           radius: float, outer_radius: float, cursor: np.ndarray,
           out: np.ndarray) -> tuple[int, int]:
    """Counts the pairs within ``radius`` and within ``outer_radius`` (the larger) of the
    points sorted by cell key (keys (m,), positions (m, 3), ids (m,)), and writes as many of
    the former as fit into ``out`` (cap, 2).

    ``row_low`` (4,) is each half-shell row's lowest key relative to a point's own; each row
    has a ``cursor`` (4,) (set here) that only moves forward, as the keys increase along the
    sorted points and so do the rows' keys.
    """
    m = skey.size
    cursor[:] = 0
    r2, outer2 = radius * radius, outer_radius * outer_radius
    k = 0
    n_outer = 0
    for p in range(m):
        key = skey[p]
        x, y, z = spos[p, 0], spos[p, 1], spos[p, 2]
        for r in range(-1, row_low.size):
            if r < 0:  # own row: the own cell's later points, then the cell at dx = +1
                q, high = p + 1, key + 1
            else:
                low = key + row_low[r]
                q = cursor[r]
                while q < m and skey[q] < low:
                    q += 1
                cursor[r] = q
                high = low + 2
            while q < m and skey[q] <= high:
                dx, dy, dz = spos[q, 0] - x, spos[q, 1] - y, spos[q, 2] - z
                d2 = dx * dx + dy * dy + dz * dz
                if d2 <= outer2:
                    n_outer += 1
                    if d2 <= r2:
                        if k < out.shape[0]:
                            out[k, 0] = min(sid[p], sid[q])
                            out[k, 1] = max(sid[p], sid[q])
                        k += 1
                q += 1
    return k, n_outer


@kernel(allocates=True)
def pairs_within_counting(points: np.ndarray, radius: float,
                          outer_radius: float) -> tuple[np.ndarray, int]:
    """:func:`pairs_within` ``radius``, and how many pairs are within ``outer_radius`` (at
    least ``radius``; what a larger radius would find, at the cost of cells that large)."""
    n = points.shape[1]
    outer_radius = max(radius, outer_radius)
    h = outer_radius * CELL_MARGIN
    if not h > 0.0:
        h = 1.0  # radius 0 (or negative or NaN: no pairs): any cell edge will do
    keys, ids, stride_y, stride_z = _cell_keys(points, h)
    if not radius >= 0.0:
        keys, ids = keys[:0], ids[:0]
    skey, sid = _sort_by_key(keys, ids)
    spos = np.empty((sid.size, 3))
    for p in range(sid.size):
        for c in range(3):
            spos[p, c] = points[c, sid[p]]
    row_low = _ROWS[:, 0] * stride_y + _ROWS[:, 1] * stride_z - 1
    cursor = np.empty(_ROWS.shape[0], dtype=np.intp)
    found = np.empty((4 * n, 2), dtype=np.intp)
    k, n_outer = _sweep(skey, spos, sid, row_low, radius, outer_radius, cursor, found)
    if k > found.shape[0]:  # a second sweep rather than an array grown in the loop
        found = np.empty((k, 2), dtype=np.intp)
        _sweep(skey, spos, sid, row_low, radius, outer_radius, cursor, found)
    return found[:k], n_outer


@kernel(allocates=True)
def pairs_within(points: np.ndarray, radius: float) -> np.ndarray:
    """All pairs (k, 2) of points (3, N) at most ``radius`` apart, ``i < j``, in no particular
    order (the same for the same input). None if the radius is negative or NaN; every finite
    pair if it is infinite."""
    return pairs_within_counting(points, radius, radius)[0]


@kernel(allocates=True)
def pair_gaps(points: np.ndarray, pairs: np.ndarray, contact_m: float) -> np.ndarray:
    """Each pair's distance (k,) between its points (3, N) minus ``contact_m``."""
    gaps = np.empty(pairs.shape[0])
    for e in range(pairs.shape[0]):
        i, j = pairs[e, 0], pairs[e, 1]
        dx = points[0, j] - points[0, i]
        dy = points[1, j] - points[1, i]
        dz = points[2, j] - points[2, i]
        gaps[e] = math.sqrt(dx * dx + dy * dy + dz * dz) - contact_m
    return gaps


@kernel
def _with_bits(values: np.ndarray, top: int) -> float:
    """The first of ``values`` (N,) whose bit pattern is ``top``; 0 if none (no values).

    With it a pass finds the largest of values >= 0 as the largest of their bit patterns, which
    order such floats as their values do: an integer maximum has no NaN rules and so does not
    hold up the loop (a float one made the stray test ~1.5x slower)."""
    bits = values.view(np.int64)
    i = 0
    while i < bits.size and bits[i] != top:
        i += 1
    return values[i] if i < bits.size else 0.0


@kernel
def place_references(p0: np.ndarray, p1: np.ndarray, slack_m: float, lead: float,
                     reference: np.ndarray) -> float:
    """Reference points for a new list: each drone's start ``p0`` moved along its step to
    ``p1`` (rows (3, N)), the fastest drone's by ``lead`` times the slack, the others in
    proportion; written to ``reference`` (3, N). Returns the list's slack: ``slack_m``, or the
    longest step if that is longer (so both ends of every step lie within it of the
    reference, for ``lead`` in [0, 1]). Steps with a non-finite coordinate are ignored."""
    n = p0.shape[1]
    step2 = reference[0]  # each step's squared length, until the last pass overwrites it
    bits = step2.view(np.int64)
    top = 0
    for i in range(n):
        d2 = 0.0
        for c in range(3):
            d = p1[c, i] - p0[c, i]
            d2 += d * d
        step2[i] = d2 if d2 - d2 == 0.0 else 0.0
        top = max(top, bits[i])
    fastest2 = _with_bits(step2, top)
    fastest = math.sqrt(fastest2)
    slack = max(slack_m, fastest)
    scale = lead * slack / fastest if fastest > 0.0 else 0.0
    for i in range(n):
        for c in range(3):
            reference[c, i] = p0[c, i] + (p1[c, i] - p0[c, i]) * scale
    return slack


@kernel
def far_from_reference(p0: np.ndarray, p1: np.ndarray, reference: np.ndarray,
                       far2: np.ndarray) -> float:
    """Each drone's larger squared distance from its reference at the step's start and end,
    written to ``far2`` (N,) (inf where a coordinate is NaN); returns their maximum (0 for no
    drones). The motion being straight, a drone stays within that distance all step.
    """
    bits = far2.view(np.int64)
    top = 0
    for i in range(p0.shape[1]):
        d0 = 0.0
        d1 = 0.0
        for c in range(3):
            e0 = p0[c, i] - reference[c, i]
            e1 = p1[c, i] - reference[c, i]
            d0 += e0 * e0
            d1 += e1 * e1
        d = d0 if d0 > d1 else d1
        far2[i] = d if d0 == d0 and d1 == d1 else np.inf
        top = max(top, bits[i])
    return _with_bits(far2, top)


@kernel
def _first_contact(p0: np.ndarray, p1: np.ndarray, i: int, j: int, contact_m: float) -> float:
    """Fraction of the step at which drones ``i`` and ``j`` first touch, NaN if they do not:
    :func:`server.sim.collisions.first_contact` for one pair, operation for operation."""
    x = p0[0, j] - p0[0, i]
    y = p0[1, j] - p0[1, i]
    z = p0[2, j] - p0[2, i]
    u = (p1[0, j] - p1[0, i]) - x
    v = (p1[1, j] - p1[1, i]) - y
    w = (p1[2, j] - p1[2, i]) - z
    c = x * x + y * y + z * z - contact_m * contact_m
    if c <= 0.0:
        return 0.0
    a = u * u + v * v + w * w
    b = x * u + y * v + z * w
    disc = b * b - a * c
    if b < 0.0 and disc >= 0.0 and a > 0.0:
        t = c / (math.sqrt(disc) - b)
        if t <= 1.0:
            return t
    return np.nan


@kernel
def _touching_into(pairs: np.ndarray, gaps: np.ndarray, far2: np.ndarray, tolerance_m: float,
                   alive: np.ndarray, p0: np.ndarray, p1: np.ndarray, contact_m: float,
                   hits: np.ndarray, frac: np.ndarray) -> int:
    """Counts the touching pairs of :func:`touching`, writing as many as fit into ``hits``
    (cap, 2) and ``frac`` (cap,)."""
    m = 0
    for e in range(pairs.shape[0]):
        i, j = pairs[e, 0], pairs[e, 1]
        need = gaps[e] - tolerance_m
        if need > 0.0:
            far = max(far2[i], far2[j])
            if 4.0 * far < need * need or math.sqrt(far2[i]) + math.sqrt(far2[j]) < need:
                continue
        if not (alive[i] and alive[j]):
            continue
        t = _first_contact(p0, p1, i, j, contact_m)
        if t != t:
            continue
        if m < frac.size:
            hits[m, 0] = i
            hits[m, 1] = j
            frac[m] = t
        m += 1
    return m


@kernel(allocates=True)
def touching(pairs: np.ndarray, gaps: np.ndarray, far2: np.ndarray, tolerance_m: float,
             alive: np.ndarray, p0: np.ndarray, p1: np.ndarray,
             contact_m: float) -> tuple[np.ndarray, np.ndarray]:
    """The candidate pairs (k, 2) of alive drones that touch during the step, in the
    candidates' order, and the fraction of the step (m,) at which each first touches.

    A candidate goes to the exact test only if its drones could reach each other: the sum of
    their distances from the reference (``sqrt(far2)``, (N,)) plus ``tolerance_m`` is at least
    its ``gaps`` entry (distance at the reference minus contact, (k,)). The cheap necessary
    condition that the farther one covers half of that goes first (no square root).
    """
    hits = np.empty((16, 2), dtype=np.intp)
    frac = np.empty(16)
    m = _touching_into(pairs, gaps, far2, tolerance_m, alive, p0, p1, contact_m, hits, frac)
    if m > frac.size:
        hits = np.empty((m, 2), dtype=np.intp)
        frac = np.empty(m)
        _touching_into(pairs, gaps, far2, tolerance_m, alive, p0, p1, contact_m, hits, frac)
    return hits[:m], frac[:m]
