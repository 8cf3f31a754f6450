"""The `:` command line: an Input where Tab completes and repeated Tab cycles, as in a shell.

Tab completes the last word as far as the candidates agree and lists them in the
field's title; each further Tab puts the next candidate in the line (shift+tab the
previous one). Typing anything ends the cycle. What the candidates are is the
app's business: the widget gets a completer function and never looks at the vehicle.
"""

from __future__ import annotations

from collections.abc import Callable

from textual.binding import Binding
from textual.markup import escape

from groundnav.ui.completion import Completion, candidates_text
from groundnav.ui.widgets.edit_field import EditField

Completer = Callable[[str], Completion]


class CommandLine(EditField):
    """The command-line field.

    Args:
        completer: Line -> `Completion`, called on Tab.
        **kwargs: Passed to `EditField`.
    """

    BINDINGS = [
        Binding("tab", "complete(1)", "Complete", show=False),
        Binding("shift+tab", "complete(-1)", "Previous completion", show=False),
    ]

    def __init__(self, completer: Completer, **kwargs) -> None:
        super().__init__(**kwargs)
        self._completer = completer
        self._cycle: Completion | None = None
        self._index = -1
        self._shown = ""  # the last line Tab put in, to tell our changes from typing

    def action_complete(self, step: int) -> None:
        """Complete the line, or move to the next (step 1) / previous (-1) candidate."""
        if self._cycle is not None and len(self._cycle.lines) > 1:
            self._index = (self._index + step) % len(self._cycle.lines)
            self._show(self._cycle.lines[self._index])
            self._list(self._cycle.candidates, self._index)
            return
        found = self._completer(self.value)
        if not found.candidates:
            self.border_title = "no completions"
            self.app.bell()
            return
        self._show(found.line)
        if len(found.candidates) > 1:
            self._cycle, self._index = found, -1 if step > 0 else 0
            self._list(found.candidates, -1)
        else:
            self.border_title = ""

    def _list(self, candidates: tuple[str, ...], current: int) -> None:
        # The title is markup: escape the [current] brackets; leave room for the border's corners.
        self.border_title = escape(candidates_text(candidates, current, max(0, self.size.width - 6)))

    def _show(self, line: str) -> None:
        self._shown = line
        self.value = line
        self.cursor_position = len(line)

    def watch_value(self, value: str) -> None:
        """A change we did not make (typing) ends the cycle and clears the list."""
        if value != self._shown:
            self._cycle = None
            self.border_title = ""

    def reset(self) -> None:
        """Empty the line and forget any completion state (the line is being opened)."""
        self._shown = ""
        self._cycle = None
        self.border_title = ""
        self.value = ""
