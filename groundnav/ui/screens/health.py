"""The health screen: test-ratio bars, flags and findings, sensors, vibration, arming checks, innovations.

Both columns scroll (PageUp/PageDown, Home/End, arrows; Tab moves between them), so a
live vehicle's dozen ratios and sensors never push the arming checks off a small terminal.
"""

from __future__ import annotations

import math

from rich.text import Text
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, VerticalScroll
from textual.widgets import Static

from groundnav.ui.views import HealthView
from groundnav.ui.widgets.health_bars import GRADE_COLOUR, HealthBars
from groundnav.ui.widgets.history_plot import HistoryPlot


def group_innovations(series: tuple[tuple[str, tuple[float, ...]], ...]) -> dict[str, tuple[tuple[str, tuple[float, ...]], ...]]:
    """Group innovation series by aiding source, the name's first word (``gps_p_inn`` -> ``gps``)."""
    groups: dict[str, list[tuple[str, tuple[float, ...]]]] = {}
    for name, samples in series:
        groups.setdefault(name.split("_", 1)[0], []).append((name, samples))
    return {k: tuple(v) for k, v in groups.items()}


def _figure(value: float, unit: str) -> str:
    return f"{value:.1f} {unit}" if math.isfinite(value) else "-"


def status_text(h: HealthView) -> Text:
    """Flags, findings, sensors, vibration and arming-check reasons as text."""
    out = Text()
    out.append("Estimator: ")
    if h.grade in GRADE_COLOUR and h.grade != "unknown":
        out.append(h.grade.upper(), f"bold {GRADE_COLOUR[h.grade]}")
    else:
        out.append("no grade yet", "dim")
    if h.estimators:
        out.append("\nEstimators", "bold")
        out.append("  (difference from the autopilot's)", "dim")
        for e in h.estimators:
            out.append(f"\n {'>' if e.followed else ' '} {e.name} ({e.component}) ", "bold" if e.followed else "")
            out.append(e.grade.upper(), GRADE_COLOUR.get(e.grade, GRADE_COLOUR["unknown"]))
            if e.component != 1:
                out.append(f"  horiz {_figure(e.horizontal_m, 'm')}  vert {_figure(e.vertical_m, 'm')}"
                           f"  att {_figure(e.attitude_deg, '°')}")
    out.append("\nFlags: ", "bold")
    out.append(", ".join(h.flags) if h.flags else "none reported", "" if h.flags else "dim")
    out.append("\nFindings:", "bold")
    for finding in h.findings or ("none",):
        out.append(f"\n  - {finding}", "" if h.findings else "dim")
    out.append("\nSensors:", "bold")
    if not h.sensors:
        out.append(" no SYS_STATUS yet", "dim")
    for s in h.sensors:
        if not s.present:
            continue
        state, style = ("ok", "green") if s.healthy else ("UNHEALTHY", "bold red")
        if not s.enabled:
            state, style = "disabled", "dim"
        out.append(f"\n  {s.name:<24}")
        out.append(state, style)
    out.append("\nVibration: ", "bold")
    for axis, v, grade in zip("xyz", h.vibration_mps2, h.vibration_grades):
        style = GRADE_COLOUR.get(grade, GRADE_COLOUR["unknown"])
        out.append(f"{axis} {v:5.1f} " if math.isfinite(v) else f"{axis}   -  ", style)
    out.append("m/s2  clipping ")
    out.append(" ".join(str(c) for c in h.clipping), "red" if any(h.clipping) else "")
    out.append("\nArming checks:", "bold")
    if not h.arming_reasons:
        out.append(" no refusals reported", "dim")
    for reason in h.arming_reasons:
        out.append(f"\n  - {reason}", "yellow")
    return out


class HealthPane(Horizontal):
    """Estimator and sensor health you can read at a glance and drill into."""

    BINDINGS = [Binding("tab", "app.focus_next", "Next column")]

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self._plots: dict[str, HistoryPlot] = {}

    def compose(self) -> ComposeResult:
        """Bars and status text on the left, innovation plots on the right."""
        with VerticalScroll(id="health-left"):
            yield Static("Test ratios  (| marks the gate, 1.0)", classes="section-title")
            yield HealthBars()
            yield Static(id="health-status")
        yield VerticalScroll(Static("Innovations per aiding source", classes="section-title"), id="health-plots")

    def on_mount(self) -> None:
        """Keep the widgets the poll writes to."""
        self._bars = self.query_one(HealthBars)
        self._status = self.query_one("#health-status", Static)
        self._plot_box = self.query_one("#health-plots", VerticalScroll)
        self._shown: HealthView | None = None

    def show(self, h: HealthView, plots: bool) -> None:
        """Copy one poll's health data in; plots only when `plots` (they refresh slower)."""
        self._bars.ratios = h.ratios
        if h != self._shown:
            self._shown = h
            self._status.update(status_text(h))
        if not plots:
            return
        container = self._plot_box
        for source, series in group_innovations(h.innovations).items():
            plot = self._plots.get(source)
            if plot is None:
                plot = self._plots[source] = HistoryPlot(id=f"plot-{source}")
                plot.border_title = source
                container.mount(plot)
            plot.series = series
