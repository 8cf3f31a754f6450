"""The help screen: every key binding and the command-line vocabulary."""

from __future__ import annotations

from rich.table import Table
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import VerticalScroll
from textual.screen import ModalScreen
from textual.widgets import Static

from groundnav.ui.commands import VOCABULARY


class HelpScreen(ModalScreen[None]):
    """A scrollable list of keys per area and the `:` commands.

    Args:
        key_groups: (area title, [(keys, description), ...]) in display order.
    """

    DEFAULT_CSS = """
    HelpScreen { align: center middle; }
    HelpScreen > VerticalScroll { width: 90%; height: 90%; border: thick $accent; background: $surface; }
    """

    BINDINGS = [Binding("escape,question_mark,f10", "dismiss_help", "Close help")]

    def __init__(self, key_groups: list[tuple[str, list[tuple[str, str]]]]) -> None:
        super().__init__()
        self.key_groups = key_groups

    def compose(self) -> ComposeResult:
        """One table of keys per area, then the command vocabulary."""
        with VerticalScroll():
            for title, keys in self.key_groups:
                table = Table(title=title, title_justify="left", expand=True, show_edge=False)
                table.add_column("key", style="bold cyan", no_wrap=True)
                table.add_column("action")
                for key, description in keys:
                    table.add_row(key, description)
                yield Static(table)
            cmds = Table(title="Command line  (press : then type; MAVProxy words; Tab completes, Tab again cycles)", title_justify="left", expand=True, show_edge=False)
            cmds.add_column("command", style="bold cyan", no_wrap=True)
            cmds.add_column("does")
            for usage, description in VOCABULARY:
                cmds.add_row(usage, description)
            yield Static(cmds)
            yield Static("Quit: ctrl+q.  Esc closes this help.")

    def action_dismiss_help(self) -> None:
        """Close the help screen."""
        self.dismiss(None)
