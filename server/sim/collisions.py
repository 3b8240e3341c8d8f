"""Continuous collision detection between drones, and ground contacts, for one physics step.

Within a step every drone moves in a straight line from ``p0`` to ``p1``. Two drones of
collision radius ``r`` touch when their centres come closer than ``2 r``. For a pair with
relative position ``d(t) = d0 + t * dd`` (``t`` in [0, 1] the fraction of the step) the squared
distance is a quadratic in ``t``; its first root at ``(2 r)^2`` is found in closed form, so two
drones that pass through each other within one step still collide.

Broad phase (a Verlet list): a KD-tree of one reference point per drone, queried with the
contact distance inflated by twice a slack ``s``. While every drone stays within ``s`` of its
reference point, any pair that touches had reference points within ``2 r + 2 s``, so it is
among the candidates; the tree is rebuilt as soon as some drone wanders further (with ``s``
raised for that tree if one drone moves further than ``s`` within the very step). A reference
point is where the drone is at the rebuild; when trees live only a few steps it is moved
ahead along the drone's motion in that step (by up to ``LEAD`` times the slack), so a drone
flying on crosses its whole ball before it strays.

Each step a candidate pair goes to the exact test only if it could touch: a drone's motion in
the step stays within ``reach`` (the larger of its distances from its reference position at
the step's start and end, the motion being straight), so a pair at distance ``d_ref`` at the
reference is at least ``d_ref - reach_i - reach_j`` apart throughout the step.

The slack adapts at each rebuild: it grows (up to ``max_slack_m``) while the tree holds few
candidate pairs (under one per four drones), so fast shows rebuild less often, and shrinks
(down to ``slack_m``) when the candidates outnumber the drones (each candidate costs work in
every step, a rebuild only once per tree). None of this changes the answer: it equals the
brute-force check over all pairs.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

_SQRT3 = float(np.sqrt(3.0))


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
    """Finds the drone pairs whose spheres touch during a step; keeps a KD-tree between steps.

    ``slack_m`` is how far a drone may move from where it was when the tree was built before
    the tree is rebuilt, at first and at least; it adapts between ``slack_m`` and
    ``max_slack_m`` (see the module docstring).
    """

    #: adapting the slack: grow it while the candidates are fewer than ``GROW_BELOW`` per
    #: drone, shrink it when they are more than ``SHRINK_ABOVE`` per drone, by ``FACTOR``
    GROW_BELOW, SHRINK_ABOVE, FACTOR = 0.25, 1.0, 1.25
    #: how far ahead along its motion (as a fraction of the slack) the fastest drone's
    #: reference point is put at a rebuild, when the last tree lived fewer than
    #: ``LEAD_BELOW_STEPS`` steps (points ahead halve the rebuilds of fast shows, but keep the
    #: per-step candidate filter busy from the start, a loss when trees live long anyway)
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
        self.slack_now_m = self.slack_m  # the current tree's slack
        self._slack_next = self.slack_m  # the next tree's, before this step's own motion
        self._reference: np.ndarray | None = None  # (N,3), and its rows (3,N) below
        self._reference_rows = np.empty((3, n))
        self._scratch = np.empty((3, n))
        self._far2 = np.empty((2, n))  # squared distance from the reference at p0 and p1
        self._candidates = np.empty((0, 2), dtype=np.intp)
        self._gap_ref = np.empty(0)  # candidates' distance at the reference minus contact
        self._closest_gap = np.inf  # its minimum
        self._far2_max = [np.inf, np.inf]  # of each row of _far2
        self._last_p1 = np.full((3, n), np.nan)  # the previous step's end, rows (NaN: none)
        self._tree_steps = self.LEAD_BELOW_STEPS  # steps checked with the current tree

    @property
    def contact_m(self) -> float:
        """Centre distance at which two drones touch: twice the radius."""
        return 2.0 * self.radius_m

    def _rebuild(self, p0: np.ndarray, p1: np.ndarray) -> None:
        """Tree of ``p0``; the slack also covers this step's own motion, however large."""
        if self._reference is not None:  # adapt to how many candidates the last tree held
            per_drone = self._candidates.shape[0] / max(self.n, 1)
            if per_drone < self.GROW_BELOW:
                self._slack_next = min(self.max_slack_m, self._slack_next * self.FACTOR)
            elif per_drone > self.SHRINK_ABOVE:
                self._slack_next = max(self.slack_m, self._slack_next / self.FACTOR)
        step = p1 - p0
        longest = _SQRT3 * float(np.abs(step).max(initial=0.0))  # >= every drone's step
        self.slack_now_m = max(self._slack_next, longest)
        # Each drone's reference point lies ahead of it along this step's motion, the fastest
        # one's by LEAD times the slack: a drone that keeps going crosses its whole ball
        # before it strays (about twice the tree's life), and it starts inside it.
        self._reference = np.array(p0)
        fastest = math.sqrt(float((step * step).sum(axis=1).max(initial=0.0)))
        if fastest > 0.0 and self._tree_steps < self.LEAD_BELOW_STEPS:
            step *= self.LEAD * self.slack_now_m / fastest
            self._reference += step
        self._tree_steps = 0
        np.copyto(self._reference_rows, self._reference.T)
        tree = cKDTree(self._reference, balanced_tree=False, compact_nodes=False)
        cand = tree.query_pairs(self.contact_m + 2.0 * self.slack_now_m,
                                output_type="ndarray").astype(np.intp)
        self._candidates = cand
        gap = self._reference[cand[:, 1]] - self._reference[cand[:, 0]]
        self._gap_ref = np.sqrt((gap * gap).sum(axis=1)) - self.contact_m
        self._closest_gap = float(self._gap_ref.min(initial=np.inf))
        self._strayed(p0, 0)
        self._strayed(p1, 1)
        self.rebuilds += 1

    def _strayed(self, p: np.ndarray, row: int) -> bool:
        """Whether some drone is further than the slack from where the tree has it; leaves the
        squared distances in ``_far2[row]``.

        Dead drones count too: a falling wreck only costs a few extra rebuilds. Works in a
        preallocated buffer: fresh temporaries of this size cost page faults. Works on (3, N)
        rows: the fleets' positions are transposed views of such rows, so this is contiguous.
        """
        if self._reference is None:
            return True
        moved = self._scratch
        np.subtract(p.T, self._reference_rows, out=moved)
        moved *= moved
        far2 = self._far2[row]
        np.add(moved[0], moved[1], out=far2)
        far2 += moved[2]
        self._far2_max[row] = far2_max = float(far2.max(initial=0.0))
        return far2_max > self.slack_now_m * self.slack_now_m

    def _could_touch(self) -> np.ndarray:
        """The candidates (k,2) that come within contact distance of each other if the step's
        motion is as far from the reference as it can be (a superset of those that touch)."""
        cand = self._candidates
        longest_reach = math.sqrt(max(self._far2_max))
        if 2.0 * longest_reach + self._tolerance() < self._closest_gap:
            return cand[:0]  # no drone has come far enough for even the closest pair to touch
        reach = np.sqrt(self._far2.max(axis=0))
        near = reach[cand[:, 0]]
        near += reach[cand[:, 1]]
        near += self._tolerance()
        return cand[near >= self._gap_ref]

    def _tolerance(self) -> float:
        """Margin for rounding in the distances, m."""
        return 1e-9 * (1.0 + self.slack_now_m)

    def check(self, p0: np.ndarray, p1: np.ndarray,
              alive: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pairs of alive drones (k,2) with ``i < j`` that touch while moving from p0 to p1.

        Returns the pairs sorted by ``(i, j)`` and, for each, the fraction of the step
        ``t_frac`` (k,) in [0, 1] at which they first touch.
        """
        if p0.shape != (self.n, 3) or p1.shape != (self.n, 3):
            raise ValueError(f"positions must have shape ({self.n}, 3), got {p0.shape}, "
                             f"{p1.shape}")
        if (p0.T == self._last_p1).all():  # this step starts where the last one ended
            self._far2[0] = self._far2[1]
            self._far2_max[0] = self._far2_max[1]
            strayed = self._strayed(p1, 1)
        else:
            strayed = self._strayed(p0, 0) | self._strayed(p1, 1)
        if strayed:
            self._rebuild(p0, p1)
        self._tree_steps += 1
        np.copyto(self._last_p1, p1.T)
        cand = self._could_touch()
        if cand.size and not alive.all():
            cand = cand[alive[cand[:, 0]] & alive[cand[:, 1]]]
        if not cand.size:
            return np.empty((0, 2), dtype=np.intp), np.empty(0)
        i, j = cand[:, 0], cand[:, 1]
        d0 = p0[j] - p0[i]
        t = first_contact(d0, (p1[j] - p1[i]) - d0, self.contact_m)
        hit = ~np.isnan(t)
        pairs, t = cand[hit], t[hit]
        order = np.lexsort((pairs[:, 1], pairs[:, 0]))
        return pairs[order], t[order]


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
