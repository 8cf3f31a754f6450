"""A file picker for mission and parameter files: a directory tree plus a path field.

Typing always goes to the path field, even while the tree has focus, and Enter opens
what was typed: a highlighted tree node is only taken when it is chosen (Enter on it).
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from textual import events
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Vertical
from textual.screen import ModalScreen
from textual.widgets import DirectoryTree, Input, Label

from groundnav.ui.widgets.edit_field import EditField


class _FilteredTree(DirectoryTree):
    """A directory tree showing folders and files with the wanted suffixes."""

    def __init__(self, path: Path, suffixes: tuple[str, ...], **kwargs) -> None:
        super().__init__(path, **kwargs)
        self.suffixes = suffixes

    def filter_paths(self, paths: Iterable[Path]) -> Iterable[Path]:
        """Hide dot files and files of other types."""
        return [p for p in paths if not p.name.startswith(".") and (p.is_dir() or p.suffix.lower() in self.suffixes)]


class FilePicker(ModalScreen[Path | None]):
    """Pick a file to open or a name to save to; dismisses with the path or None.

    Args:
        title: What the file is for, e.g. ``"Open mission"``.
        start_dir: Folder shown first.
        suffixes: File types listed, lower case with the dot (``(".plan", ".waypoints")``).
        initial_name: Pre-filled file name (save).
    """

    DEFAULT_CSS = """
    FilePicker { align: center middle; }
    FilePicker > Vertical { width: 80%; height: 80%; border: thick $accent; background: $surface; }
    FilePicker DirectoryTree { height: 1fr; }
    """

    BINDINGS = [Binding("escape", "cancel", "Cancel")]

    def __init__(self, title: str, start_dir: Path, suffixes: tuple[str, ...], initial_name: str = "") -> None:
        super().__init__()
        self.title_text = title
        self.start_dir = start_dir
        self.suffixes = suffixes
        self.initial_name = initial_name

    def compose(self) -> ComposeResult:
        """Title, tree and path field."""
        with Vertical():
            yield Label(f"{self.title_text}  ({', '.join(self.suffixes)}; Enter in the field to accept, Esc to cancel)")
            yield _FilteredTree(self.start_dir, self.suffixes)
            yield EditField(value=str(self.start_dir / self.initial_name) if self.initial_name else "", placeholder="path", id="picker-path")

    def on_mount(self) -> None:
        """Focus the name field when saving, the tree when opening."""
        if self.initial_name:
            self.query_one("#picker-path", Input).focus()
        else:
            self.query_one(_FilteredTree).focus()

    def on_directory_tree_file_selected(self, event: DirectoryTree.FileSelected) -> None:
        """Put the chosen file in the path field and focus it."""
        field = self.query_one("#picker-path", Input)
        field.value = str(event.path)
        field.focus()

    def on_key(self, event: events.Key) -> None:
        """A character typed in the tree (the field consumes its own) goes to the path field.

        Keys of a fast burst already on their way to the tree arrive here in order too;
        focus moves at once, so Enter submits the field rather than the highlighted node.
        """
        if not event.is_printable or event.key == "space":  # space opens a folder in the tree
            return
        event.stop()
        event.prevent_default()
        field = self.query_one("#picker-path", Input)
        self.set_focus(field)
        field.insert_text_at_cursor(event.character or "")

    def on_input_submitted(self, event: Input.Submitted) -> None:
        """Accept the typed path (relative to the folder shown)."""
        text = event.value.strip()
        if text:
            self.dismiss(self.start_dir / Path(text).expanduser())

    def action_cancel(self) -> None:
        """Close without a path."""
        self.dismiss(None)
