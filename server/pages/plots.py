"""Small charts drawn on the server as inline SVG (no chart library, nothing to load).

Each chart is ``role="img"`` with a ``<title>`` and a ``<desc>`` giving the numbers that
matter, so a screen reader gets what the picture says. Coordinates: a fixed
:data:`WIDTH` x :data:`HEIGHT` view box, scaled by CSS to the column width; data are mapped
linearly, gaps (None, inf, NaN) break a line instead of being drawn as zero. Colours come
from CSS classes (``series-0``.., ``mark-danger``, ``mark-warn``) in ``showlab.css``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from markupsafe import Markup, escape

WIDTH, HEIGHT = 640.0, 240.0
LEFT, RIGHT, TOP, BOTTOM = 52.0, 12.0, 12.0, 36.0
TICKS = 5


@dataclass(frozen=True)
class Series:
    label: str
    y: Sequence[float | None]


@dataclass(frozen=True)
class Mark:
    """A horizontal line at ``y`` (e.g. d_safe) with its label; ``kind``: danger or warn."""

    y: float
    label: str
    kind: str


def _values(y: Sequence[float | None]) -> np.ndarray:
    return np.array([np.nan if v is None else v for v in y], dtype=np.float64)


def _nice_ticks(lo: float, hi: float) -> np.ndarray:
    """About :data:`TICKS` round values covering [lo, hi]."""
    span = max(hi - lo, 1e-9)
    raw = span / TICKS
    step = 10.0 ** np.floor(np.log10(raw))
    step *= next(m for m in (1.0, 2.0, 2.5, 5.0, 10.0) if raw <= m * step)
    return np.arange(np.floor(lo / step) * step, hi + step * 0.5, step)


def _fmt(v: float) -> str:
    return f"{v:.3g}"


class PlotFrame:
    """Data -> view box mapping, with axes and grid lines."""

    def __init__(self, x_lo: float, x_hi: float, y_lo: float, y_hi: float) -> None:
        self.x_ticks = _nice_ticks(x_lo, x_hi)
        self.y_ticks = _nice_ticks(y_lo, y_hi)
        self.x0, self.x1 = x_lo, max(x_hi, self.x_ticks[-1]) if x_hi > x_lo else x_lo + 1.0
        self.y0, self.y1 = min(y_lo, self.y_ticks[0]), max(y_hi, self.y_ticks[-1])
        if self.y1 <= self.y0:
            self.y1 = self.y0 + 1.0

    def px(self, x: np.ndarray) -> np.ndarray:
        return LEFT + (x - self.x0) / (self.x1 - self.x0) * (WIDTH - LEFT - RIGHT)

    def py(self, y: np.ndarray) -> np.ndarray:
        return HEIGHT - BOTTOM - (y - self.y0) / (self.y1 - self.y0) * (HEIGHT - TOP - BOTTOM)

    def axes(self, x_label: str, y_label: str) -> list[str]:
        out = []
        for v in self.y_ticks:
            y = float(self.py(np.float64(v)))
            out.append(f'<line class="grid" x1="{LEFT}" x2="{WIDTH - RIGHT}" y1="{y:.1f}" '
                       f'y2="{y:.1f}"/><text class="tick" x="{LEFT - 6}" y="{y + 4:.1f}" '
                       f'text-anchor="end">{_fmt(v)}</text>')
        for v in self.x_ticks:
            if v > self.x1 + 1e-9:
                continue
            x = float(self.px(np.float64(v)))
            out.append(f'<text class="tick" x="{x:.1f}" y="{HEIGHT - BOTTOM + 16}" '
                       f'text-anchor="middle">{_fmt(v)}</text>')
        out.append(f'<text class="axis-label" x="{(LEFT + WIDTH - RIGHT) / 2}" '
                   f'y="{HEIGHT - 4}" text-anchor="middle">{escape(x_label)}</text>')
        out.append(f'<text class="axis-label" x="12" y="{(TOP + HEIGHT - BOTTOM) / 2}" '
                   f'text-anchor="middle" transform="rotate(-90 12 '
                   f'{(TOP + HEIGHT - BOTTOM) / 2})">{escape(y_label)}</text>')
        return out


def svg_figure(title: str, desc: str, body: list[str], legend: list[tuple[str, str]]) -> Markup:
    keys = "".join(f'<li><span class="swatch {cls}" aria-hidden="true"></span>{escape(label)}'
                   f"</li>" for cls, label in legend)
    return Markup(  # noqa: S704 - every text above is escaped
        f'<figure class="chart"><svg viewBox="0 0 {WIDTH:g} {HEIGHT:g}" role="img" '
        f'aria-label="{escape(title)}"><title>{escape(title)}</title><desc>{escape(desc)}'
        f'</desc>{"".join(body)}</svg>'
        + (f'<ul class="legend">{keys}</ul>' if keys else "") + "</figure>")


def _polylines(frame: PlotFrame, x: np.ndarray, y: np.ndarray, cls: str) -> list[str]:
    """One polyline per run of finite values (a gap breaks the line)."""
    ok = np.isfinite(y)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], ok.astype(np.int8), [0]])))
    out = []
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        pts = " ".join(f"{px:.1f},{py:.1f}" for px, py in
                       zip(frame.px(x[a:b]), frame.py(y[a:b]), strict=True))
        out.append(f'<polyline class="line {cls}" points="{pts}"/>')
    return out


def line_chart(title: str, desc: str, t: Sequence[float], series: Sequence[Series],
               x_label: str, y_label: str, marks: Sequence[Mark] = ()) -> Markup:
    """Lines of ``series`` over ``t`` with horizontal ``marks``."""
    x = np.asarray(t, dtype=np.float64)
    ys = [_values(s.y) for s in series]
    finite = np.concatenate([y[np.isfinite(y)] for y in ys] + [np.array([m.y for m in marks])])
    if x.size == 0 or finite.size == 0:
        return Markup('<p class="empty">No data to plot.</p>')
    frame = PlotFrame(float(x[0]), float(x[-1]), min(0.0, float(finite.min())),
                   float(finite.max()) * 1.05)
    body = frame.axes(x_label, y_label)
    for m in marks:
        y = float(frame.py(np.float64(m.y)))
        body.append(f'<line class="mark mark-{m.kind}" x1="{LEFT}" x2="{WIDTH - RIGHT}" '
                    f'y1="{y:.1f}" y2="{y:.1f}"/><text class="mark-label mark-{m.kind}" '
                    f'x="{WIDTH - RIGHT - 4}" y="{y - 4:.1f}" text-anchor="end">'
                    f"{escape(m.label)}</text>")
    for k, y in enumerate(ys):
        body += _polylines(frame, x, y, f"series-{k}")
    legend = [(f"series-{k}", s.label) for k, s in enumerate(series)]
    return svg_figure(title, desc, body, legend)


def bar_chart(title: str, desc: str, values: Sequence[float], x_label: str,
              y_label: str) -> Markup:
    """One bar per value (index 0.. on the x axis), e.g. the path length of each drone."""
    v = np.asarray(values, dtype=np.float64)
    if v.size == 0:
        return Markup('<p class="empty">No data to plot.</p>')
    frame = PlotFrame(-0.5, v.size - 0.5, 0.0, float(v.max()) * 1.05 or 1.0)
    frame.x0, frame.x1 = -0.5, v.size - 0.5
    frame.x_ticks = np.unique(np.linspace(0, v.size - 1, min(v.size, 8)).round())
    body = frame.axes(x_label, y_label)
    width = max(1.0, 0.8 * (WIDTH - LEFT - RIGHT) / v.size)
    xs, tops = frame.px(np.arange(v.size, dtype=np.float64)), frame.py(v)
    base = HEIGHT - BOTTOM
    body += [f'<rect class="bar" x="{x - width / 2:.1f}" y="{top:.1f}" width="{width:.1f}" '
             f'height="{base - top:.1f}"><title>drone {i}: {val:.2f}</title></rect>'
             for i, (x, top, val) in enumerate(zip(xs, tops, v, strict=True))]
    return svg_figure(title, desc, body, [])
