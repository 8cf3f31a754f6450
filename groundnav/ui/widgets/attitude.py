"""A text attitude indicator: artificial horizon, roll/pitch figures and a heading tape."""

from __future__ import annotations

import math

from rich.text import Text
from textual.reactive import reactive
from textual.widget import Widget

from groundnav.ui.views import AttitudeView, quantized

SKY = "on dodger_blue3"
GROUND = "on dark_orange3"
#: Pitch scale of the horizon, rows per degree of pitch.
ROWS_PER_DEG = 0.15
_CARDINALS = {0: "N", 45: "NE", 90: "E", 135: "SE", 180: "S", 225: "SW", 270: "W", 315: "NW"}


def _tenth_degree(angle_rad: float) -> float:
    return math.radians(quantized(math.degrees(angle_rad), 1)) if math.isfinite(angle_rad) else math.nan


def _deg(angle_rad: float, fmt: str) -> str:
    """Degrees for display; "-" (never "nan") when unknown."""
    return format(math.degrees(angle_rad), fmt) if math.isfinite(angle_rad) else "-".rjust(len(format(0.0, fmt)))


def horizon_text(att: AttitudeView, width: int, height: int) -> Text:
    """Draw the horizon ball: sky above the tilted horizon line, ground below.

    Args:
        att: Attitude, radians (roll right and pitch up positive).
        width: Cells across.
        height: Rows.
    """
    roll, pitch = att.roll_rad, att.pitch_rad
    if not (math.isfinite(roll) and math.isfinite(pitch)):  # no attitude yet: an empty ball, not a guess
        return Text("\n".join(" " * width for _ in range(height)))
    cx, cy = (width - 1) / 2, (height - 1) / 2
    slope = math.tan(max(-1.5, min(1.5, roll)))
    shift = math.degrees(pitch) * ROWS_PER_DEG
    wing = "-=(+)=-"
    w0 = int(round(cx - len(wing) // 2))
    out = Text(no_wrap=True)
    for row in range(height):
        cells: list[tuple[str, str]] = []
        for col in range(width):
            x_rows = (col - cx) / 2.0  # cells are about twice as tall as wide
            y_horizon = cy + shift - slope * x_rows
            style = SKY if row < y_horizon - 0.5 else GROUND
            ch = " "
            if abs(row - y_horizon) < 0.5:
                ch = "_" if abs(slope) < 0.3 else ("/" if slope > 0 else "\\")
            if row == round(cy) and w0 <= col < w0 + len(wing):
                ch, style = wing[col - w0], f"bold yellow {style}"
            if cells and cells[-1][1] == style:
                cells[-1] = (cells[-1][0] + ch, style)
            else:
                cells.append((ch, style))
        for run, style in cells:
            out.append(run, style)
        if row < height - 1:
            out.append("\n")
    return out


def heading_tape(yaw_rad: float, width: int) -> Text:
    """A compass tape centred on the heading, 5 degrees per cell."""
    if not math.isfinite(yaw_rad):
        return Text("")
    hdg = math.degrees(yaw_rad) % 360.0
    cells = [" "] * width
    centre = width // 2
    for col in range(width):
        deg = (round(hdg / 5) * 5 + (col - centre) * 5) % 360
        if deg % 45 == 0:
            label = _CARDINALS[deg]
            for i, ch in enumerate(label):
                if col + i < width:
                    cells[col + i] = ch
        elif deg % 15 == 0 and cells[col] == " ":
            cells[col] = "."
    cells[centre] = "|" if cells[centre] == " " or cells[centre] == "." else cells[centre]
    return Text("".join(cells), "bold")


class AttitudeIndicator(Widget):
    """Roll, pitch and heading drawn in text, with the values in degrees."""

    DEFAULT_CSS = """
    AttitudeIndicator { width: 27; height: 11; }
    """

    attitude: reactive[AttitudeView] = reactive(AttitudeView)

    def validate_attitude(self, a: AttitudeView) -> AttitudeView:
        """Keep the attitude to the 0.1 degree shown: jitter below it repaints nothing."""
        return AttitudeView(*(_tenth_degree(v) for v in (a.roll_rad, a.pitch_rad, a.yaw_rad)))

    def render(self) -> Text:
        """Draw horizon, figures and tape to fit the widget."""
        width = max(9, self.size.width)
        height = max(3, self.size.height - 3)
        a = self.attitude
        text = horizon_text(a, width, height)
        text.append("\n")
        text.append(f"roll {_deg(a.roll_rad, '+6.1f')}  pitch {_deg(a.pitch_rad, '+6.1f')}\n")
        text.append(f"HDG {_deg(a.yaw_rad % (2 * math.pi), '05.1f')}\n")
        text.append_text(heading_tape(a.yaw_rad, width))
        return text
