"""The messages log: vehicle STATUSTEXT and ground-station notes, coloured by severity."""

from __future__ import annotations

from collections.abc import Iterable

from rich.text import Text
from textual.widgets import RichLog

from groundnav.ui.views import SEVERITY_NAMES, LogLine

#: Style per MAV_SEVERITY (0 EMERGENCY ... 7 DEBUG).
SEVERITY_STYLE = ("bold white on red", "bold red", "bold red", "red", "yellow", "cyan", "", "dim")


def log_line_text(line: LogLine) -> Text:
    """Format one message: time, severity word, text."""
    sev = min(max(line.severity, 0), 7)
    style = SEVERITY_STYLE[sev]
    text = Text(no_wrap=True)
    text.append(f"{line.t_s:8.1f} ", "dim")
    text.append(f"{SEVERITY_NAMES[sev]:<9} ", style)
    text.append(line.text, style)
    return text


class MessagesLog(RichLog):
    """Scrolling message history, newest at the bottom, capped at 500 lines."""

    DEFAULT_CSS = """
    MessagesLog { height: 8; border: round $panel; }
    """

    def __init__(self, **kwargs) -> None:
        super().__init__(max_lines=500, wrap=False, markup=False, **kwargs)
        self.border_title = "Messages"
        self.lines_added = 0

    def add(self, lines: Iterable[LogLine]) -> None:
        """Append messages in order."""
        for line in lines:
            self.write(log_line_text(line))
            self.lines_added += 1
