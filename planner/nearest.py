"""Nearest neighbours and the closest pair, without importing scipy for small point sets.

Below :data:`BRUTE_LIMIT` pairs these compute every distance with numpy; above it they build
a ``scipy.spatial.cKDTree``, imported on first use. Importing scipy.spatial costs about
0.4 CPU-seconds: most of a 16-drone student script's start-up, which every graded run pays
again in the sandbox. Both routes return the same distances; among equally near points the
brute route lists the lower index first, the tree in its own order.
"""

from __future__ import annotations

import numpy as np

#: Largest number of point pairs computed by brute force (256 x 256; 0.5 MB of distances,
#: a few ms: a tree is faster once scipy is loaded, so brute force stays small).
BRUTE_LIMIT = 1 << 16


def nearest(points: np.ndarray, queries: np.ndarray, k: int = 1
            ) -> tuple[np.ndarray, np.ndarray]:
    """Each query's ``k`` nearest of ``points`` (P, D), nearest first: distances (Q, k) in
    the points' unit and indices (Q, k) into ``points``. Requires 1 <= k <= P."""
    points, queries = np.asarray(points, dtype=np.float64), np.asarray(queries, dtype=np.float64)
    if not 1 <= k <= len(points):
        raise ValueError(f"k must be between 1 and the {len(points)} points, got {k}")
    if len(points) * len(queries) > BRUTE_LIMIT:
        from scipy.spatial import cKDTree

        dist, idx = cKDTree(points).query(queries, k=k)
        return dist.reshape(len(queries), k), idx.reshape(len(queries), k).astype(np.int64)
    diff = queries[:, None, :] - points[None, :, :]
    sq = np.einsum("qpd,qpd->qp", diff, diff)
    idx = np.argsort(sq, axis=1, kind="stable")[:, :k]
    return np.sqrt(np.take_along_axis(sq, idx, axis=1)), idx.astype(np.int64)


def closest_pair(points: np.ndarray) -> tuple[float, tuple[int, int]]:
    """The smallest distance between two of ``points`` (K, D), and that pair (i < j);
    ``(inf, (0, 0))`` for fewer than two points."""
    points = np.asarray(points, dtype=np.float64)
    if len(points) < 2:
        return float("inf"), (0, 0)
    if len(points) ** 2 > BRUTE_LIMIT:
        from scipy.spatial import cKDTree

        dist, idx = cKDTree(points).query(points, k=2)
        i = int(np.argmin(dist[:, 1]))
        j = int(idx[i, 1] if idx[i, 1] != i else idx[i, 0])  # a duplicate may list i second
        return float(dist[i, 1]), (min(i, j), max(i, j))
    diff = points[:, None, :] - points[None, :, :]
    sq = np.einsum("ijd,ijd->ij", diff, diff)
    np.fill_diagonal(sq, np.inf)
    i, j = np.unravel_index(int(np.argmin(sq)), sq.shape)  # row-major: the first has i < j
    return float(np.sqrt(sq[i, j])), (int(i), int(j))
