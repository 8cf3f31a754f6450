"""Altitude, speeds and position figures for the fly screen."""

from __future__ import annotations

import math

from rich.text import Text
from textual.reactive import reactive
from textual.widget import Widget

from groundnav.ui.views import FlightView, quantized


def _f(value: float, fmt: str) -> str:
    return format(value, fmt) if math.isfinite(value) else "-"


def flight_text(v: FlightView) -> Text:
    """Render the figures as aligned label/value lines."""
    rows = (
        ("alt rel", f"{_f(v.alt_rel_m, '7.1f')} m"),
        ("alt AMSL", f"{_f(v.alt_amsl_m, '7.1f')} m"),
        ("ground spd", f"{_f(v.groundspeed_mps, '7.1f')} m/s"),
        ("climb", f"{_f(v.climb_mps, '+7.1f')} m/s"),
        ("lat", f"{_f(v.lat_deg, '.7f')}"),
        ("lon", f"{_f(v.lon_deg, '.7f')}"),
        ("landed", v.landed_state),
    )
    out = Text(no_wrap=True)
    for i, (label, value) in enumerate(rows):
        if i:
            out.append("\n")
        out.append(f"{label:<11}", "dim")
        out.append(value, "bold")
    return out


class FlightPanel(Widget):
    """Altitudes, speeds and position."""

    DEFAULT_CSS = """
    FlightPanel { height: 7; }
    """

    flight: reactive[FlightView] = reactive(FlightView)

    def validate_flight(self, v: FlightView) -> FlightView:
        """Keep the figures to the digits shown: noise below them repaints nothing."""
        return FlightView(quantized(v.lat_deg, 7), quantized(v.lon_deg, 7), quantized(v.alt_rel_m, 1),
                          quantized(v.alt_amsl_m, 1), quantized(v.groundspeed_mps, 1), quantized(v.climb_mps, 1),
                          v.landed_state)

    def render(self) -> Text:
        """Draw the figures."""
        return flight_text(self.flight)
