"""The always-visible status line: link, mode, armed, GPS, battery, estimator, waypoint, time."""

from __future__ import annotations

import math
from dataclasses import replace

from rich.text import Text
from textual.reactive import reactive
from textual.widget import Widget

from groundnav.ui.views import LINK_LOST, LINK_OK, LINK_WAITING, StatusView, quantized

GRADE_STYLE = {"green": "bold green", "amber": "bold yellow", "red": "bold red"}
GPS_FIX_NAMES = {0: "no GPS", 1: "no fix", 2: "2D", 3: "3D", 4: "DGPS", 5: "RTK float", 6: "RTK fixed"}
#: Shown instead of the vehicle's fields while it heartbeats MAV_STATE_BOOT (the simulator's
#: first run compiles its kernels for about a minute; its mode, GPS and battery mean nothing yet).
BOOTING_TEXT = "vehicle starting (compiling, first run only)"


def _num(value: float, fmt: str, unit: str) -> str:
    return f"{value:{fmt}}{unit}" if math.isfinite(value) else "-"


def format_flight_time(seconds: float) -> str:
    """Format a duration as M:SS (or H:MM:SS from one hour)."""
    s = int(max(0.0, seconds)) if math.isfinite(seconds) else 0
    h, rem = divmod(s, 3600)
    m, sec = divmod(rem, 60)
    return f"{h}:{m:02d}:{sec:02d}" if h else f"{m}:{sec:02d}"


def _fields(v: StatusView, short: bool, sign: bool = True) -> list[tuple[str, str]]:
    """(text, style) per field, in priority order; `short` drops the labels a reader can do without,
    `sign` False the link's signing state (the last thing given up for room)."""
    if v.link_state == LINK_OK:
        loss = f"LINK {v.link_loss_pct:.0f}%" + ("" if short else " loss")
        link = (loss, "green" if v.link_loss_pct < 10 else "yellow")
    elif v.link_state == LINK_LOST:
        link = ("LINK LOST", "bold white on red")
    elif v.link_state == LINK_WAITING:
        link = ("LINK waiting", "yellow")
    else:
        link = ("OFFLINE" if short else "OFFLINE (planning)", "dim")
    if v.booting:
        return [link, (BOOTING_TEXT, "bold yellow")]
    fix = GPS_FIX_NAMES.get(v.gps_fix_type, str(v.gps_fix_type))
    gps = f"GPS {fix}({v.satellites})" if short else f"GPS {fix} {v.satellites} sats"
    low = math.isfinite(v.battery_pct) and v.battery_pct < 25
    bat = f"BAT {_num(v.battery_v, '.1f', 'V')} {_num(v.battery_pct, '.0f', '%')}"
    if short:  # "15.9V 71%" says what it is; an unknown battery still needs its label
        bat = bat.removeprefix("BAT ") if math.isfinite(v.battery_v) else "BAT -"
    wp = f"WP {v.wp_current}/{v.wp_total} {_num(v.wp_dist_m, '.0f', 'm')}" if v.wp_total > 0 and v.wp_current >= 0 else "WP -"
    signed = (v.signing, "green" if v.signing == "signed" else "bold yellow")
    signing = [signed] if v.link_state == LINK_OK and sign else []
    which = [(f"SYS {v.sysid}" + ("" if short else f" of {v.vehicles}"), "bold cyan")] if v.vehicles > 1 else []
    breach = [("FENCE BREACH", "bold white on red")] if v.fence_breached else []
    return [
        *which,
        link,
        *breach,
        *signing,
        (v.mode, "bold"),
        ("ARMED", "bold red") if v.armed else ("disarmed", "green"),
        (gps, "green" if v.gps_fix_type >= 3 else "yellow"),
        (bat, "red" if low else ""),
        (" ".join(("EST", *([v.estimator_source] if v.estimator_source else []), v.estimator_grade)),
         GRADE_STYLE.get(v.estimator_grade, "dim")),
        (wp, ""),
        (format_flight_time(v.flight_time_s), ""),
    ]


def _join(fields: list[tuple[str, str]], separator: str) -> Text:
    t = Text(no_wrap=True, overflow="ellipsis")
    for i, (text, style) in enumerate(fields):
        if i:
            t.append(separator)
        t.append(text, style)
    return t


def status_text(v: StatusView, width: int = 0, mission_note: str = "") -> Text:
    """Render a status view as one line that fits `width` cells when it can.

    The full wording is used when it fits; otherwise labels shorten ("GPS 3D(14)"
    for "GPS 3D 14 sats"), the separators narrow and, last, the signing state
    ("signed"/"UNSIGNED") goes, so no flight field is lost at 80 columns. `mission_note` ("not uploaded"...) is added last, only if there is room.

    Args:
        v: The vehicle state.
        width: Cells available; 0 means no limit.
        mission_note: The planner's mission state, "" for none.
    """
    note = [(f"● {mission_note}", "bold yellow")] if mission_note else []
    forms = ((False, " | ", True), (True, " | ", True), (True, "  ", True), (True, "  ", False))
    attempts = [(short, sep, sign, extra) for extra in (note, []) for short, sep, sign in forms]
    for short, sep, sign, extra in attempts:
        text = _join(_fields(v, short, sign) + extra, sep)
        if not width or text.cell_len <= width:
            return text
    return text


class StatusLine(Widget):
    """One line of vehicle state, always on screen, worded to fit its width."""

    DEFAULT_CSS = """
    StatusLine { height: 1; }
    """

    status: reactive[StatusView] = reactive(StatusView)

    def validate_status(self, v: StatusView) -> StatusView:
        """Keep only what the line shows (the heartbeat age is the banner's; figures to their digits)."""
        return replace(v, heartbeat_age_s=math.nan, link_loss_pct=quantized(v.link_loss_pct, 0),
                       battery_v=quantized(v.battery_v, 1), battery_pct=quantized(v.battery_pct, 0),
                       wp_dist_m=quantized(v.wp_dist_m, 0))
    #: The planner's mission state ("not uploaded", "modified since upload"), "" when in step.
    mission_note: reactive[str] = reactive("")

    def render(self) -> Text:
        """Draw the status line."""
        return status_text(self.status, self.content_size.width, self.mission_note)
