"""The confirmation dialog every motor-moving action (and a risky quit) goes through."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Vertical
from textual.screen import ModalScreen
from textual.widgets import Label


class ConfirmDialog(ModalScreen[bool]):
    """Ask "really do X?"; dismisses with True on y/enter, False on n/escape.

    Args:
        question: What will happen, e.g. ``"ARM the motors"``.
        detail: Why it needs confirming.
    """

    DEFAULT_CSS = """
    ConfirmDialog { align: center middle; }
    ConfirmDialog > Vertical { width: 60; height: auto; border: thick $warning; background: $surface; padding: 1 2; }
    ConfirmDialog Label { width: 100%; }
    ConfirmDialog #confirm-question { text-style: bold; }
    """

    BINDINGS = [
        Binding("y,enter", "answer(True)", "Yes, do it"),
        Binding("n,escape", "answer(False)", "No, cancel"),
    ]

    def __init__(self, question: str, detail: str = "This can move the motors.") -> None:
        super().__init__()
        self.question = question
        self.detail = detail

    def compose(self) -> ComposeResult:
        """The question and the keys that answer it."""
        with Vertical():
            yield Label(f"{self.question}?", id="confirm-question")
            yield Label(f"{self.detail}  [y]/Enter: yes   [n]/Esc: no", markup=False)

    def action_answer(self, yes: bool) -> None:
        """Close the dialog with the answer."""
        self.dismiss(yes)
