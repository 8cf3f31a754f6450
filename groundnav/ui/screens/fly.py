"""The fly screen: attitude, altitude and speeds, the local map, the messages log, flight keys."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.message import Message

from groundnav.ui.views import MapView, Snapshot
from groundnav.ui.widgets.attitude import AttitudeIndicator
from groundnav.ui.widgets.flight_panel import FlightPanel
from groundnav.ui.widgets.local_map import LocalMap
from groundnav.ui.widgets.messages_log import MessagesLog


class FlyPane(Vertical, can_focus=True):
    """Everything needed while flying; its keys ask the app to run flight commands."""

    BINDINGS = [
        Binding("a", "fly('arm')", "Arm"),
        Binding("t", "fly('takeoff')", "Takeoff"),
        Binding("m", "fly('mission start')", "Start mission"),
        Binding("h", "fly('mode hold')", "Hold"),
        Binding("r", "fly('rtl')", "RTL"),
        Binding("l", "fly('land')", "Land"),
        Binding("D", "fly('disarm')", "Disarm"),
    ]

    class CommandRequested(Message):
        """The user pressed a flight key; `text` is the equivalent command line."""

        def __init__(self, text: str) -> None:
            super().__init__()
            self.text = text

    def compose(self) -> ComposeResult:
        """Attitude and figures on the left, the map on the right, messages below."""
        with Horizontal(id="fly-top"):
            with Vertical(id="fly-left"):
                yield AttitudeIndicator()
                yield FlightPanel()
            yield LocalMap(id="fly-map")
        yield MessagesLog(id="fly-messages")

    def on_mount(self) -> None:
        """Keep the widgets the poll writes to."""
        self._attitude = self.query_one(AttitudeIndicator)
        self._flight = self.query_one(FlightPanel)
        self._map = self.query_one(LocalMap)

    def action_fly(self, text: str) -> None:
        """Ask the app to run a flight command (it confirms anything moving motors)."""
        self.post_message(self.CommandRequested(text))

    def show(self, snap: Snapshot, map_view: MapView | None) -> None:
        """Copy one poll's data into the widgets; the map only when `map_view` is given."""
        self._attitude.attitude = snap.attitude
        self._flight.flight = snap.flight
        if map_view is not None:
            self._map.view = map_view
