"""Histograms drawn on the server as inline SVG, in the charts' style of
:mod:`server.pages.plots` (its frame, axes, ``<title>``/``<desc>`` and CSS classes).

:func:`histogram` counts values into equal bins over ``[lo, hi]`` (a value on ``hi`` goes in
the last bin; values outside are clipped into the end bins, so every value is counted once).
``log=True`` bins ``log10`` of the values, for quantities spanning decades such as a
collision probability; values at or below zero (a probability of exactly 0) are counted in
the lowest bin and the description says how many there were.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from markupsafe import Markup, escape

from server.pages.plots import BOTTOM, HEIGHT, Mark, PlotFrame, svg_figure

BINS = 10


def bin_counts(values: Sequence[float], lo: float, hi: float, bins: int = BINS
               ) -> tuple[np.ndarray, np.ndarray]:
    """(edges (bins + 1,), counts (bins,)) of ``values`` over ``[lo, hi]``, ends clipped."""
    v = np.clip(np.asarray(values, dtype=np.float64), lo, hi)
    if hi <= lo:
        hi = lo + 1.0
    counts, edges = np.histogram(v, bins=bins, range=(lo, hi))
    return edges, counts


def log_ticks(low: float, high: float, most: int = 7) -> np.ndarray:
    """Whole exponents in ``[low, high]`` (at most ``most``: every second, third ... one)."""
    exps = np.arange(np.ceil(low), np.floor(high) + 1.0)
    return exps[:: int(np.ceil(exps.size / most)) or 1] if exps.size else np.array([low])


def histogram(title: str, values: Sequence[float], x_label: str, *, log: bool = False,
              lo: float | None = None, hi: float | None = None, bins: int = BINS,
              mark: Mark | None = None) -> Markup:
    """How many of ``values`` fall in each bin; ``mark`` a vertical line (e.g. epsilon) in
    the values' unit. ``lo``/``hi`` default to the values' range."""
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], dtype=np.float64)
    if v.size == 0:
        return Markup(f'<p class="empty">{escape(title)}: no graded run yet.</p>')  # noqa: S704
    zeros = int((v <= 0).sum()) if log else 0
    data = np.log10(np.maximum(v, 1e-300)) if log else v
    if log:
        floor = data[v > 0].min() if zeros < v.size else -12.0
        data = np.where(v > 0, data, floor)
    low = (np.log10(lo) if log else lo) if lo is not None else float(data.min())
    high = (np.log10(hi) if log else hi) if hi is not None else float(data.max())
    if mark is not None:
        m = np.log10(mark.y) if log else mark.y
        low, high = min(low, m), max(high, m)
    if high <= low:
        low, high = low - 0.5, high + 0.5
    edges, counts = bin_counts(data, low, high, bins)
    frame = PlotFrame(low, high, 0.0, float(counts.max()) * 1.1)
    frame.x0, frame.x1 = low, high
    frame.x_ticks = log_ticks(low, high) if log else \
        frame.x_ticks[(frame.x_ticks >= low - 1e-9) & (frame.x_ticks <= high + 1e-9)]
    body = frame.axes(x_label, "count")
    if log:  # the x ticks are exponents: label them as powers of ten
        body = [b.replace(">", ">1e", 1).replace(".0<", "<") if b.startswith(
            '<text class="tick"') else b for b in body]
    base = HEIGHT - BOTTOM
    for a, b, n in zip(edges[:-1], edges[1:], counts, strict=True):
        x0, x1, top = float(frame.px(a)), float(frame.px(b)), float(frame.py(np.float64(n)))
        label = (f"1e{a:.1f} to 1e{b:.1f}" if log else f"{a:.3g} to {b:.3g}") + f": {n}"
        body.append(f'<rect class="bar" x="{x0 + 1:.1f}" y="{top:.1f}" '
                    f'width="{max(x1 - x0 - 2, 1):.1f}" height="{base - top:.1f}">'
                    f"<title>{escape(label)}</title></rect>")
    if mark is not None:
        x = float(frame.px(np.float64(np.log10(mark.y) if log else mark.y)))
        body.append(f'<line class="mark mark-{mark.kind}" x1="{x:.1f}" x2="{x:.1f}" y1="12" '
                    f'y2="{base}"/><text class="mark-label mark-{mark.kind}" x="{x + 4:.1f}" '
                    f'y="24">{escape(mark.label)}</text>')
    desc = (f"{v.size} values from {v.min():.3g} to {v.max():.3g}"
            + (f"; {zeros} exactly 0, counted in the lowest bin" if zeros else "")
            + "; counts per bin: " + ", ".join(str(int(n)) for n in counts))
    return svg_figure(title, desc, body, [])

