"""A braille line plot of one or more short histories (innovation, altitude...)."""

from __future__ import annotations

import math

from rich.text import Text
from textual.reactive import reactive
from textual.widget import Widget

from groundnav.ui.braille import Canvas

SERIES_COLOURS = ("cyan", "magenta", "yellow", "green", "red", "blue")


def plot_text(series: tuple[tuple[str, tuple[float, ...]], ...], width: int, height: int) -> Text:
    """Render named series as braille lines sharing one y axis, with a legend line.

    Args:
        series: (name, samples oldest first) pairs; non-finite samples are gaps.
        width: Cells across (the y labels use 8).
        height: Rows (one is the legend).
    """
    values = [v for _, s in series for v in s if math.isfinite(v)]
    if not values:
        return Text("no data yet", "dim")
    lo, hi = min(values), max(values)
    if hi - lo < 1e-9:
        lo, hi = lo - 1.0, hi + 1.0
    plot_w = max(4, width - 8)
    rows = max(2, height - 1)
    canvas = Canvas(plot_w, rows)
    for k, (_, samples) in enumerate(series):
        n = len(samples)
        if n < 2:
            continue
        colour = SERIES_COLOURS[k % len(SERIES_COLOURS)]
        pts: list[tuple[float, float]] = []
        for i, v in enumerate(samples):
            if not math.isfinite(v):
                canvas.polyline(pts, colour)
                pts = []
                continue
            x = i / (n - 1) * (canvas.width_dots - 1)
            y = (hi - v) / (hi - lo) * (canvas.height_dots - 1)
            pts.append((x, y))
        canvas.polyline(pts, colour)
        if len(pts) == 1:
            canvas.set_dot(round(pts[0][0]), round(pts[0][1]), colour)
    out = Text(no_wrap=True)
    for r, row in enumerate(canvas.runs()):
        label = f"{hi:7.2f} " if r == 0 else (f"{lo:7.2f} " if r == rows - 1 else " " * 8)
        out.append(label, "dim")
        for run, colour in row:
            out.append(run, colour or "")
        out.append("\n")
    for k, (name, samples) in enumerate(series):
        last = next((v for v in reversed(samples) if math.isfinite(v)), math.nan)
        out.append(f"  {name} {last:+.2f}" if math.isfinite(last) else f"  {name} -", SERIES_COLOURS[k % len(SERIES_COLOURS)])
    return out


class HistoryPlot(Widget):
    """A small live plot; the app sets `series` at the plot refresh rate."""

    DEFAULT_CSS = """
    HistoryPlot { height: 7; }
    """

    series: reactive[tuple[tuple[str, tuple[float, ...]], ...]] = reactive(())

    def render(self) -> Text:
        """Draw the plot to fit the widget."""
        return plot_text(self.series, self.size.width, self.size.height)
