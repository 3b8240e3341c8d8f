"""Continuous collision detection between drones, and ground contacts, for one physics step.

Within a step every drone moves in a straight line from ``p0`` to ``p1``. Two drones of
collision radius ``r`` touch when their centres come closer than ``2 r``. For a pair with
relative position ``d(t) = d0 + t * dd`` (``t`` in [0, 1] the fraction of the step) the squared
distance is a quadratic in ``t``; its first root at ``(2 r)^2`` is found in closed form, so two
drones that pass through each other within one step still collide.

Broad phase: a KD-tree of the positions at some reference step, queried with the contact
distance inflated by twice a slack ``s``. While every drone stays within ``s`` of its reference
position, any pair that touches was within ``2 r + 2 s`` at the reference, so it is among the
candidates; the tree is rebuilt as soon as some drone wanders further (with ``s`` raised for
that tree if one drone moves further than ``s`` within the very step). The result equals the
brute-force check over all pairs.
"""

from __future__ import annotations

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
    the tree is rebuilt: larger means fewer rebuilds but more candidate pairs to check.
    """

    def __init__(self, radius_m: float, n: int, slack_m: float = 0.5) -> None:
        if not radius_m > 0:
            raise ValueError(f"collision radius must be > 0 m, got {radius_m}")
        if not slack_m > 0:
            raise ValueError(f"broad-phase slack must be > 0 m, got {slack_m}")
        self.radius_m = float(radius_m)
        self.n = n
        self.slack_m = float(slack_m)
        self.rebuilds = 0
        self._slack_now = self.slack_m
        self._reference: np.ndarray | None = None
        self._scratch = np.empty((n, 3))
        self._candidates = np.empty((0, 2), dtype=np.intp)

    @property
    def contact_m(self) -> float:
        """Centre distance at which two drones touch: twice the radius."""
        return 2.0 * self.radius_m

    def _rebuild(self, p0: np.ndarray, p1: np.ndarray) -> None:
        """Tree of ``p0``; the slack also covers this step's own motion, however large."""
        longest = _SQRT3 * float(np.abs(p1 - p0).max(initial=0.0))  # >= every drone's step
        self._slack_now = max(self.slack_m, longest)
        self._reference = np.array(p0)
        tree = cKDTree(self._reference, balanced_tree=False, compact_nodes=False)
        self._candidates = tree.query_pairs(self.contact_m + 2.0 * self._slack_now,
                                            output_type="ndarray").astype(np.intp)
        self.rebuilds += 1

    def _strayed(self, p: np.ndarray) -> bool:
        """Whether some drone is further than the slack from where the tree has it.

        Dead drones count too: a falling wreck only costs a few extra rebuilds. Works in a
        preallocated buffer: fresh temporaries of this size cost page faults.
        """
        if self._reference is None:
            return True
        moved = self._scratch
        np.subtract(p, self._reference, out=moved)
        moved *= moved
        far2 = moved[:, 0] + moved[:, 1]
        far2 += moved[:, 2]
        return bool(far2.max(initial=0.0) > self._slack_now * self._slack_now)

    def check(self, p0: np.ndarray, p1: np.ndarray,
              alive: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pairs of alive drones (k,2) with ``i < j`` that touch while moving from p0 to p1.

        Returns the pairs sorted by ``(i, j)`` and, for each, the fraction of the step
        ``t_frac`` (k,) in [0, 1] at which they first touch.
        """
        if p0.shape != (self.n, 3) or p1.shape != (self.n, 3):
            raise ValueError(f"positions must have shape ({self.n}, 3), got {p0.shape}, "
                             f"{p1.shape}")
        if self._strayed(p0) or self._strayed(p1):
            self._rebuild(p0, p1)
        cand = self._candidates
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
    ids = np.flatnonzero(alive & (z0 > height_m) & (z1 <= height_m))
    return ids, (z0[ids] - height_m) / (z0[ids] - z1[ids])
