"""Sampling a running show into a :class:`~planner.recording.Recording`, and the LED state.

:class:`LedState` holds what each drone was told to show (colour, effect, period, since when)
and computes the colour it *actually* shows at a time, vectorized over drones, with the effects
of :mod:`planner.leds`. Phases run from the moment the command took effect on the drone. A
crashed drone's lights are off.

:class:`Recorder` keeps samples in preallocated chunks (no per-frame list of arrays) and
assembles the recording at the end. Large chunks live in memory whose pages are mapped in up
front (:func:`large_array`): a sample of 10 000 drones otherwise spends most of its time in page
faults on fresh memory.
"""

from __future__ import annotations

import mmap
from dataclasses import dataclass

import numpy as np

from planner.leds import EFFECT_CODE, SOLID, effect_phase, shown_colors
from planner.recording import Event, Recording
from server.sim.kernels.recording import store_pos_vel

#: Arrays at least this large (bytes) are mapped with their pages populated up front.
LARGE_ARRAY_MIN_BYTES = 2 << 20
_POPULATED = (mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS | mmap.MAP_POPULATE
              if hasattr(mmap, "MAP_POPULATE") else None)


def large_array(shape: tuple[int, ...], dtype: np.dtype | type) -> np.ndarray:
    """A zero-filled array; if it is large, in anonymous memory whose pages the kernel
    populates when mapping it (``MAP_POPULATE``): one call instead of a page fault per 4 KiB
    at first touch, which otherwise costs a sample of 10 000 drones most of its time.

    Falls back to :func:`numpy.zeros` for small arrays and where ``MAP_POPULATE`` is missing.
    """
    dtype = np.dtype(dtype)
    nbytes = int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
    if nbytes < LARGE_ARRAY_MIN_BYTES or _POPULATED is None:
        return np.zeros(shape, dtype)
    memory = mmap.mmap(-1, nbytes, flags=_POPULATED)
    return np.frombuffer(memory, dtype=dtype).reshape(shape)


class LedState:
    """Per-drone LED commands: rgb (N,3) u8, effect code (N,), period (N,) s, start (N,) s."""

    def __init__(self, n: int) -> None:
        self.rgb = np.zeros((n, 3), dtype=np.uint8)
        self.effect = np.zeros(n, dtype=np.uint8)
        self.period_s = np.ones(n)
        self.since_s = np.zeros(n)
        self.off = np.zeros(n, dtype=bool)

    def set(self, drone: int, rgb: tuple[int, int, int], effect: str, period_s: float,
            t_s: float) -> None:
        """Drone ``drone`` shows ``rgb`` with ``effect`` from ``t_s`` (values already checked)."""
        self.rgb[drone] = rgb
        self.effect[drone] = EFFECT_CODE[effect]
        self.period_s[drone] = period_s
        self.since_s[drone] = t_s

    def shown(self, t_s: float) -> np.ndarray:
        """(N,3) uint8: the colour each drone shows at ``t_s``."""
        out = self.rgb.copy()
        animated = np.flatnonzero(self.effect != SOLID)
        if animated.size:
            out[animated] = self._animate(animated, t_s)
        out[self.off] = 0
        return out

    def _animate(self, ids: np.ndarray, t_s: float) -> np.ndarray:
        phase = effect_phase(t_s - self.since_s[ids], self.period_s[ids])
        return shown_colors(self.rgb[ids], self.effect[ids], phase)


@dataclass(frozen=True)
class Frame:
    """One recorded sample handed to live listeners. Do not modify the arrays."""

    t_s: float
    pos: np.ndarray  # (N,3) float32 m
    led: np.ndarray  # (N,3) uint8, as shown
    state: np.ndarray  # (N,) uint8 DroneState


class Recorder:
    """Samples t, pos, vel, led, state into chunks of ``chunk`` frames."""

    def __init__(self, n: int, rate_hz: float, chunk: int = 256) -> None:
        self.n = n
        self.rate_hz = rate_hz
        self._chunk = chunk
        self._chunks: list[dict[str, np.ndarray]] = []
        self._used = chunk  # rows used in the last chunk; == chunk means "allocate one"
        self.n_samples = 0
        self.last_t_s = -np.inf

    def next_sample_s(self) -> float:
        """Show time of the next sample on the fixed grid ``k / rate_hz``."""
        return self.n_samples / self.rate_hz

    def _new_chunk(self) -> None:
        c, n = self._chunk, self.n
        self._chunks.append({
            "t": np.empty(c), "pos": large_array((c, n, 3), np.float32),
            "vel": large_array((c, n, 3), np.float32), "led": large_array((c, n, 3), np.uint8),
            "state": large_array((c, n), np.uint8)})
        self._used = 0

    def sample(self, t_s: float, pos: np.ndarray, vel: np.ndarray, led: np.ndarray,
               state: np.ndarray) -> Frame:
        """Store one sample (copied, cast to the recording's dtypes); returns it as a Frame."""
        if self._used == self._chunk:
            self._new_chunk()
        rows, i = self._chunks[-1], self._used
        rows["t"][i] = t_s
        store_pos_vel(pos.T, vel.T, rows["pos"][i], rows["vel"][i])
        rows["led"][i] = led
        rows["state"][i] = state
        self._used += 1
        self.n_samples += 1
        self.last_t_s = t_s
        return Frame(t_s, rows["pos"][i], rows["led"][i], rows["state"][i])

    def recording(self, events: list[Event], meta: dict, link: dict[str, np.ndarray],
                  targets: np.ndarray | None = None) -> Recording:
        """All samples so far as a Recording (``meta['sample_rate_hz']`` is set)."""
        fields = {}
        for name in ("t", "pos", "vel", "led", "state"):
            parts = [c[name] for c in self._chunks[:-1]] + [self._chunks[-1][name][:self._used]]
            whole = large_array((sum(len(p) for p in parts), *parts[0].shape[1:]),
                                parts[0].dtype)
            fields[name] = np.concatenate(parts, out=whole)
        meta = {**meta, "sample_rate_hz": self.rate_hz}
        return Recording(**fields, events=sorted(events, key=lambda e: e.t_s), meta=meta,
                         link=link, targets=targets)
