"""Estimator test ratios as coloured bars with their values, coloured by the grade the model gave them.

One bar per aiding source under its plain label, as QGC's estimator panel shows them, and
a dim detail line under it with the raw names the vehicle sent ("mag_tr 0.40  mag_ratio 0.10").
"""

from __future__ import annotations

import math

from rich.text import Text
from textual.reactive import reactive
from textual.widget import Widget

from groundnav.ui.views import RatioView

#: Bar full scale (test ratio); the gate (1.0) sits at half width.
FULL_SCALE = 2.0


GRADE_COLOUR = {"green": "green", "amber": "yellow", "red": "red", "unknown": "grey50"}


def ratio_bar(r: RatioView, bar_cells: int, name_cells: int) -> Text:
    """One row: name, bar (with a mark at the gate) and value."""
    grade = r.grade
    colour = GRADE_COLOUR.get(grade, GRADE_COLOUR["unknown"])
    out = Text(no_wrap=True)
    out.append(f"{r.name:<{name_cells}} ")
    filled = 0 if not math.isfinite(r.value) else int(round(min(r.value, FULL_SCALE) / FULL_SCALE * bar_cells))
    gate = bar_cells // 2
    for i in range(bar_cells):
        if i < filled:
            out.append("█", colour)
        else:
            out.append("|" if i == gate else "·", "grey50")
    value = f"{r.value:5.2f}" if math.isfinite(r.value) else "  n/a"
    out.append(f" {value} ", f"bold {colour}")
    out.append(grade, colour)
    return out


class HealthBars(Widget):
    """Every source's test ratio as a bar (the | mark is the gate, ratio 1) over its raw names."""

    DEFAULT_CSS = """
    HealthBars { height: auto; min-height: 3; }
    """

    ratios: reactive[tuple[RatioView, ...]] = reactive((), layout=True)

    def render(self) -> Text:
        """Draw one bar per source, its raw names below."""
        if not self.ratios:
            return Text("no estimator status received yet", "dim")
        name_cells = max(len(r.name) for r in self.ratios)
        bar_cells = max(10, self.size.width - name_cells - 15)
        out = Text(no_wrap=True, overflow="ellipsis")
        for i, r in enumerate(self.ratios):
            if i:
                out.append("\n")
            out.append_text(ratio_bar(r, bar_cells, name_cells))
            if r.detail:
                out.append(f"\n  {r.detail}", "dim")
        return out

    def get_content_height(self, container, viewport, width: int) -> int:
        """Two rows per source (one when it has no detail)."""
        return max(1, sum(2 if r.detail else 1 for r in self.ratios))
