"""Time chunks: how the metric passes walk a recording in O(N * chunk) memory."""

from __future__ import annotations

from collections.abc import Iterator

#: Elements (samples x drones) processed per time chunk.
CHUNK_ELEMENTS = 2_000_000


def time_chunks(n_samples: int, n_drones: int, overlap: int) -> Iterator[tuple[int, int]]:
    """Sample ranges [k0, k1) covering 0..n_samples, each next one starting ``overlap``
    samples before the last one ended, so every span of ``overlap`` intervals (``overlap + 1``
    samples) lies wholly inside one range; about :data:`CHUNK_ELEMENTS` elements each."""
    step = max(overlap + 2, CHUNK_ELEMENTS // max(n_drones, 1))
    k0 = 0
    while True:
        k1 = min(n_samples, k0 + step)
        yield k0, k1
        if k1 >= n_samples:
            return
        k0 = k1 - overlap
