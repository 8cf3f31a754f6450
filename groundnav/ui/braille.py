"""A small braille dot canvas: 2 x 4 dots per character cell, one colour per cell.

Pure Python with no Textual import, so the map and plot widgets stay thin and the
drawing is testable on its own. Coordinates are dots, x to the right and y down;
`Canvas.cells()` yields (character, colour) per cell row.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

#: Bit of each dot within a braille character, indexed [dot_row][dot_col].
_DOT_BITS = ((0x01, 0x08), (0x02, 0x10), (0x04, 0x20), (0x40, 0x80))
_BRAILLE_BASE = 0x2800


class Canvas:
    """A width x height cell grid of braille dots plus overlaid text.

    Args:
        width_cells: Columns of character cells.
        height_cells: Rows of character cells.
    """

    def __init__(self, width_cells: int, height_cells: int) -> None:
        self.width_cells = max(1, width_cells)
        self.height_cells = max(1, height_cells)
        self._bits = [[0] * self.width_cells for _ in range(self.height_cells)]
        self._colour: list[list[str | None]] = [[None] * self.width_cells for _ in range(self.height_cells)]
        self._text: dict[tuple[int, int], tuple[str, str | None]] = {}

    @property
    def width_dots(self) -> int:
        """Canvas width in dots."""
        return self.width_cells * 2

    @property
    def height_dots(self) -> int:
        """Canvas height in dots."""
        return self.height_cells * 4

    def set_dot(self, x: int, y: int, colour: str | None = None) -> None:
        """Set one dot; dots outside the canvas are ignored."""
        if 0 <= x < self.width_dots and 0 <= y < self.height_dots:
            row, col = y // 4, x // 2
            self._bits[row][col] |= _DOT_BITS[y % 4][x % 2]
            if colour is not None:
                self._colour[row][col] = colour

    def line(self, x0: float, y0: float, x1: float, y1: float, colour: str | None = None) -> None:
        """Draw a straight line between two dot positions."""
        if not all(math.isfinite(v) for v in (x0, y0, x1, y1)):
            return
        steps = int(max(abs(x1 - x0), abs(y1 - y0), 1.0))
        steps = min(steps, 4 * (self.width_dots + self.height_dots))
        for i in range(steps + 1):
            f = i / steps
            self.set_dot(round(x0 + (x1 - x0) * f), round(y0 + (y1 - y0) * f), colour)

    def polyline(self, points: Sequence[tuple[float, float]], colour: str | None = None) -> None:
        """Draw connected line segments through dot positions."""
        for (xa, ya), (xb, yb) in zip(points, points[1:]):
            self.line(xa, ya, xb, yb, colour)

    def circle(self, cx: float, cy: float, rx: float, ry: float, colour: str | None = None) -> None:
        """Draw an ellipse outline (a circle when the axes have equal scale)."""
        if not all(math.isfinite(v) for v in (cx, cy, rx, ry)):
            return
        n = int(min(max(8.0, 2 * math.pi * max(rx, ry)), 400))
        for i in range(n):
            a = 2 * math.pi * i / n
            self.set_dot(round(cx + rx * math.cos(a)), round(cy + ry * math.sin(a)), colour)

    def text(self, col: int, row: int, label: str, colour: str | None = None) -> None:
        """Overlay a text label starting at a cell; it hides the dots underneath."""
        for i, ch in enumerate(label):
            if 0 <= col + i < self.width_cells and 0 <= row < self.height_cells:
                self._text[(row, col + i)] = (ch, colour)

    def cells(self) -> Iterable[list[tuple[str, str | None]]]:
        """Yield each cell row as a list of (character, colour or None)."""
        for r in range(self.height_cells):
            out: list[tuple[str, str | None]] = []
            for c in range(self.width_cells):
                if (r, c) in self._text:
                    out.append(self._text[(r, c)])
                else:
                    bits = self._bits[r][c]
                    out.append((chr(_BRAILLE_BASE + bits) if bits else " ", self._colour[r][c]))
            yield out

    def runs(self) -> Iterable[list[tuple[str, str | None]]]:
        """Yield each cell row as runs of (text, colour) with one colour per run (fewer spans to style)."""
        for row in self.cells():
            runs: list[tuple[str, str | None]] = []
            for ch, colour in row:
                if runs and runs[-1][1] == colour:
                    runs[-1] = (runs[-1][0] + ch, colour)
                else:
                    runs.append((ch, colour))
            yield runs

    def plain_lines(self) -> list[str]:
        """The canvas as plain text lines (no colour)."""
        return ["".join(ch for ch, _ in row) for row in self.cells()]
