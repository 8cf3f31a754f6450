"""The always-visible status line: link, mode, armed, GPS, battery, estimator, waypoint, time."""

from __future__ import annotations

import math

from rich.text import Text
from textual.reactive import reactive
from textual.widget import Widget

from groundnav.ui.views import LINK_LOST, LINK_OK, LINK_WAITING, StatusView

GRADE_STYLE = {"green": "bold green", "amber": "bold yellow", "red": "bold red"}
GPS_FIX_NAMES = {0: "no GPS", 1: "no fix", 2: "2D", 3: "3D", 4: "DGPS", 5: "RTK float", 6: "RTK fixed"}


def _num(value: float, fmt: str, unit: str) -> str:
    return f"{value:{fmt}}{unit}" if math.isfinite(value) else "-"


def format_flight_time(seconds: float) -> str:
    """Format a duration as M:SS (or H:MM:SS from one hour)."""
    s = int(max(0.0, seconds)) if math.isfinite(seconds) else 0
    h, rem = divmod(s, 3600)
    m, sec = divmod(rem, 60)
    return f"{h}:{m:02d}:{sec:02d}" if h else f"{m}:{sec:02d}"


def status_text(v: StatusView) -> Text:
    """Render a status view as one line of styled text."""
    t = Text(no_wrap=True, overflow="ellipsis")
    if v.link_state == LINK_OK:
        t.append(f"LINK {v.link_loss_pct:.0f}% loss", "green" if v.link_loss_pct < 10 else "yellow")
    elif v.link_state == LINK_LOST:
        t.append("LINK LOST", "bold white on red")
    elif v.link_state == LINK_WAITING:
        t.append("LINK waiting", "yellow")
    else:
        t.append("OFFLINE (planning)", "dim")
    t.append(" | ")
    t.append(v.mode, "bold")
    t.append(" | ")
    t.append("ARMED" if v.armed else "disarmed", "bold red" if v.armed else "green")
    t.append(" | GPS ")
    fix = GPS_FIX_NAMES.get(v.gps_fix_type, str(v.gps_fix_type))
    t.append(f"{fix} {v.satellites} sats", "green" if v.gps_fix_type >= 3 else "yellow")
    t.append(" | BAT ")
    low = math.isfinite(v.battery_pct) and v.battery_pct < 25
    t.append(f"{_num(v.battery_v, '.1f', 'V')} {_num(v.battery_pct, '.0f', '%')}", "red" if low else "")
    t.append(" | EST ")
    t.append(v.estimator_grade, GRADE_STYLE.get(v.estimator_grade, "dim"))
    t.append(" | WP ")
    if v.wp_total > 0 and v.wp_current >= 0:
        t.append(f"{v.wp_current}/{v.wp_total} {_num(v.wp_dist_m, '.0f', 'm')}")
    else:
        t.append("-")
    t.append(f" | {format_flight_time(v.flight_time_s)}")
    return t


class StatusLine(Widget):
    """One line of vehicle state, always on screen."""

    DEFAULT_CSS = """
    StatusLine { height: 1; }
    """

    status: reactive[StatusView] = reactive(StatusView)

    def render(self) -> Text:
        """Draw the status line."""
        return status_text(self.status)
