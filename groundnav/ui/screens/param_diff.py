"""Review a parameter file against the vehicle before sending: pick the rows to send."""

from __future__ import annotations

import math
from dataclasses import dataclass

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Vertical
from textual.screen import ModalScreen
from textual.widgets import Label, SelectionList
from textual.widgets.selection_list import Selection


@dataclass(frozen=True)
class ParamChange:
    """One difference between a file and the vehicle.

    Attributes:
        name: Parameter name.
        vehicle_value: Value on the vehicle (NaN when it has no such parameter).
        file_value: Value in the file.
        problem: Why it cannot be sent ("" when it can).
    """

    name: str
    vehicle_value: float
    file_value: float
    problem: str = ""


class ParamDiffScreen(ModalScreen[list[ParamChange] | None]):
    """The differences, sendable ones pre-selected; space toggles, Enter sends the selection.

    Args:
        source: The file's name, for the title.
        changes: The differences.
    """

    DEFAULT_CSS = """
    ParamDiffScreen { align: center middle; }
    ParamDiffScreen > Vertical { width: 90%; height: 80%; border: thick $accent; background: $surface; }
    ParamDiffScreen SelectionList { height: 1fr; }
    """

    BINDINGS = [
        Binding("ctrl+w,s", "send", "Send selected"),
        Binding("escape", "cancel", "Cancel"),
    ]

    def __init__(self, source: str, changes: list[ParamChange]) -> None:
        super().__init__()
        self.source = source
        self.changes = changes

    def compose(self) -> ComposeResult:
        """Title, the selectable differences and the keys."""
        with Vertical():
            yield Label(f"{self.source}: {len(self.changes)} difference(s) from the vehicle")
            options = []
            for i, c in enumerate(self.changes):
                vehicle = "-" if math.isnan(c.vehicle_value) else f"{c.vehicle_value:.6g}"
                note = f"   ({c.problem})" if c.problem else ""
                options.append(Selection(f"{c.name:<16} vehicle {vehicle:>12}  ->  file {c.file_value:.6g}{note}", i, not c.problem, disabled=bool(c.problem)))
            yield SelectionList[int](*options)
            yield Label("space: toggle   s / ctrl+w: send selected   Esc: send nothing")

    def on_mount(self) -> None:
        """Focus the list."""
        self.query_one(SelectionList).focus()

    def action_send(self) -> None:
        """Close, returning the selected differences."""
        chosen = self.query_one(SelectionList).selected
        self.dismiss([self.changes[i] for i in sorted(chosen)])

    def action_cancel(self) -> None:
        """Close without sending."""
        self.dismiss(None)
