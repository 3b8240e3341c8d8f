"""Continuous collision detection between drones, and ground contacts, for one physics step.

Within a step every drone moves in a straight line from ``p0`` to ``p1``. Two drones of
collision radius ``r`` touch when their centres come closer than ``2 r``. For a pair with
relative position ``d(t) = d0 + t * dd`` (``t`` in [0, 1] the fraction of the step) the squared
distance is a quadratic in ``t``; its first root at ``(2 r)^2`` is found in closed form, so two
drones that pass through each other within one step still collide.

Broad phase (a Verlet list): one reference point per drone, and the candidate pairs whose
reference points are within the contact distance plus twice a slack ``s``, found by a cell
list (:func:`server.sim.kernels.broadphase.pairs_within`: the points radix-sorted into cubic
cells about that distance wide, each cell compared with its neighbours; O(N) plus the pairs
for any spread of positions). While every drone stays within ``s`` of its reference point, any
pair that touches had reference points within ``2 r + 2 s``, so it is among the candidates.
Each step one compiled pass over the drones finds how far each has come from its reference
point at the step's start and end; the list is rebuilt as soon as some drone is further than
``s`` (with ``s`` raised for that list if one drone moves further than ``s`` within the very
step). A reference point is where the drone is at the rebuild; when lists live only a few
steps it is moved ahead along the drone's motion in that step (by up to ``LEAD`` times the
slack), so a drone flying on crosses its whole ball before it strays.

Each step a candidate pair goes to the exact test only if it could touch: a drone's motion in
the step stays within ``reach`` (the larger of its distances from its reference point at the
step's start and end, the motion being straight), so a pair at distance ``d_ref`` at the
reference is at least ``d_ref - reach_i - reach_j`` apart throughout the step. The filter and
the exact test on its survivors are one compiled pass over the candidates, skipped altogether
while no drone has come far enough for even the closest candidate pair to touch.

The slack adapts at each rebuild, looking ahead: the cell list also counts the pairs within
the distance the next list would use with the slack grown by ``FACTOR``, and the slack grows
(up to ``max_slack_m``) only if those stay few (at most one per four drones), so fast shows
rebuild less often without paying for candidates in every step; it shrinks (down to
``slack_m``) when the candidates outnumber the drones. A rebuild costs about 30 ns per drone
and a candidate about 1.5 ns per step in which the filter runs, so a slack that brings in each
drone's neighbours rarely pays. None of this changes the answer: it equals the brute-force
check over all pairs.
"""

from __future__ import annotations

import math

import numpy as np

from server.sim.kernels import broadphase as bp


def first_contact(d0: np.ndarray, dd: np.ndarray, contact_m: float) -> np.ndarray:
    """Fraction of the step (k,) at which ``|d0 + t dd|`` first reaches ``contact_m``; NaN if never.

    ``d0`` (k,3) is the relative position at the start of the step and ``dd`` (k,3) its change
    over the step. A pair already touching at the start gets 0.
    """
    (x, y, z), (u, v, w) = d0.T, dd.T
    a = u * u + v * v + w * w
    b = x * u + y * v + z * w
    c = x * x + y * y + z * z - contact_m * contact_m
    disc = b * b - a * c
    approaching = (b < 0) & (disc >= 0) & (a > 0)
    root = np.sqrt(np.maximum(disc, 0.0))
    # (-b - root) / a, written as c / (-b + root) to avoid cancellation when the root is small.
    t = np.divide(c, root - b, out=np.full(a.shape, np.nan), where=approaching)
    t[~(t <= 1.0)] = np.nan
    t[c <= 0] = 0.0
    return t


class ContinuousCollider:
    """Finds the drone pairs whose spheres touch during a step; keeps a Verlet list between
    steps.

    ``slack_m`` is how far a drone may move from its reference point before the list is
    rebuilt, at first and at least; it adapts between ``slack_m`` and ``max_slack_m`` (see the
    module docstring).
    """

    #: adapting the slack: grow it while the candidates are fewer than ``GROW_BELOW`` per
    #: drone, shrink it when they are more than ``SHRINK_ABOVE`` per drone, by ``FACTOR``
    GROW_BELOW, SHRINK_ABOVE, FACTOR = 0.25, 1.0, 1.25
    #: how far ahead along its motion (as a fraction of the slack) the fastest drone's
    #: reference point is put at a rebuild, when the last list lived fewer than
    #: ``LEAD_BELOW_STEPS`` steps (points ahead halve the rebuilds of fast shows, but keep the
    #: per-step candidate filter busy from the start, a loss when lists live long anyway)
    LEAD, LEAD_BELOW_STEPS = 0.9, 16

    def __init__(self, radius_m: float, n: int, slack_m: float = 0.5,
                 max_slack_m: float = 4.0) -> None:
        if not radius_m > 0:
            raise ValueError(f"collision radius must be > 0 m, got {radius_m}")
        if not 0 < slack_m <= max_slack_m:
            raise ValueError(f"broad-phase slack must satisfy 0 < slack_m <= max_slack_m, got "
                             f"{slack_m} and {max_slack_m}")
        self.radius_m = float(radius_m)
        self.n = n
        self.slack_m = float(slack_m)
        self.max_slack_m = float(max_slack_m)
        self.rebuilds = 0
        self.slack_now_m = self.slack_m  # the current list's slack
        self._slack_next = self.slack_m  # the next list's, before its first step's own motion
        self._reference: np.ndarray | None = None  # (3, N) rows
        self._far2 = np.empty(n)  # squared distance from the reference, larger of p0 and p1
        self._far2_max = np.inf
        self._candidates = np.empty((0, 2), dtype=np.intp)  # i < j
        self._gap_ref = np.empty(0)  # candidates' distance at the reference minus contact
        self._closest_gap = np.inf  # its minimum
        self._list_steps = self.LEAD_BELOW_STEPS  # steps checked with the current list

    @property
    def contact_m(self) -> float:
        """Centre distance at which two drones touch: twice the radius."""
        return 2.0 * self.radius_m

    def _rebuild(self, p0: np.ndarray, p1: np.ndarray) -> None:
        """A new list around this step's rows (3, N); its slack also covers the step's own
        motion, however large. Picks the next list's slack too."""
        if self._reference is None:
            self._reference = np.empty((3, self.n))
        # Each drone's reference point lies ahead of it along this step's motion, the fastest
        # one's by LEAD times the slack: a drone that keeps going crosses its whole ball
        # before it strays (about twice the list's life), and it starts inside it.
        lead = self.LEAD if self._list_steps < self.LEAD_BELOW_STEPS else 0.0
        self.slack_now_m = bp.place_references(p0, p1, self._slack_next, lead, self._reference)
        self._list_steps = 0
        grown = min(self.max_slack_m, self._slack_next * self.FACTOR)
        self._candidates, n_grown = bp.pairs_within_counting(
            self._reference, self._reach(self.slack_now_m), self._reach(grown))
        self._gap_ref = bp.pair_gaps(self._reference, self._candidates, self.contact_m)
        self._closest_gap = float(self._gap_ref.min(initial=np.inf))
        self._far2_max = bp.far_from_reference(p0, p1, self._reference, self._far2)
        self.rebuilds += 1
        if n_grown <= self.GROW_BELOW * self.n:
            self._slack_next = grown
        elif self._candidates.shape[0] > self.SHRINK_ABOVE * self.n:
            self._slack_next = max(self.slack_m, self._slack_next / self.FACTOR)

    def _reach(self, slack_m: float) -> float:
        """How far apart two reference points may be for their drones to touch while both
        stay within ``slack_m`` of them, m (with the rounding margin)."""
        return self.contact_m + 2.0 * slack_m + self._tolerance()

    def _could_reach(self) -> bool:
        """Whether some drone has come far enough from its reference for the closest
        candidate pair to touch this step."""
        return 2.0 * math.sqrt(self._far2_max) + self._tolerance() >= self._closest_gap

    def _tolerance(self) -> float:
        """Margin for rounding in the distances, m."""
        return 1e-9 * (1.0 + self.slack_now_m)

    def check(self, p0: np.ndarray, p1: np.ndarray,
              alive: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pairs of alive drones (k,2) with ``i < j`` that touch while moving from p0 to p1.

        ``p0``, ``p1`` are (N,3); transposed views of (3,N) C-contiguous rows (the fleets'
        layout) are used without a copy. Returns the pairs sorted by ``(i, j)`` and, for each,
        the fraction of the step ``t_frac`` (k,) in [0, 1] at which they first touch.
        """
        if p0.shape != (self.n, 3) or p1.shape != (self.n, 3):
            raise ValueError(f"positions must have shape ({self.n}, 3), got {p0.shape}, "
                             f"{p1.shape}")
        rows0, rows1 = _rows(p0), _rows(p1)
        if self._reference is not None:
            self._far2_max = bp.far_from_reference(rows0, rows1, self._reference, self._far2)
        if not self._far2_max <= self.slack_now_m * self.slack_now_m:  # some drone strayed
            self._rebuild(rows0, rows1)
        self._list_steps += 1
        if not (self._candidates.size and self._could_reach()):
            return np.empty((0, 2), dtype=np.intp), np.empty(0)
        pairs, frac = bp.touching(self._candidates, self._gap_ref, self._far2,
                                  self._tolerance(), np.ascontiguousarray(alive, dtype=np.bool_),
                                  rows0, rows1, self.contact_m)
        if len(pairs) > 1:
            order = np.lexsort((pairs[:, 1], pairs[:, 0]))
            pairs, frac = pairs[order], frac[order]
        return pairs, frac


def _rows(p: np.ndarray) -> np.ndarray:
    """Positions (N, 3) as float64 rows (3, N), C-contiguous: a view if ``p`` is a transposed
    view of such rows (as the fleets keep them), else a copy."""
    return np.ascontiguousarray(p.T, dtype=np.float64)


def ground_contacts(p0: np.ndarray, p1: np.ndarray, alive: np.ndarray,
                    height_m: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Alive drones whose centre comes down to ``height_m`` during the step.

    Returns their ids (k,) and the fraction of the step (k,) at which each reached it. A drone
    already at or below that height at the start is not reported (it is resting, not landing).
    """
    z0, z1 = p0[:, 2], p1[:, 2]
    if z1.min(initial=np.inf) > height_m:  # the usual case in flight: nobody is down there
        return np.empty(0, dtype=np.intp), np.empty(0)
    ids = np.flatnonzero(alive & (z0 > height_m) & (z1 <= height_m))
    return ids, (z0[ids] - height_m) / (z0[ids] - z1[ids])
