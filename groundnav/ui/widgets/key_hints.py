"""The key hints row: every active binding as "key description", wrapped instead of cut off.

Textual's `Footer` is one row and scrolls sideways, so at 80 columns most of the plan
screen's keys fall off its right end. This widget packs the same bindings (the focused
widget's first, then the screen's and the app's, as the Footer orders them) into as
many rows as the width needs, never splitting a hint.
"""

from __future__ import annotations

from rich.text import Text
from textual.screen import Screen
from textual.widget import Widget

#: Cells between two hints.
GAP = 2


def pack_hints(hints: list[tuple[str, str]], width: int) -> list[list[tuple[str, str]]]:
    """Split (key, description) hints into rows of at most `width` cells.

    A hint wider than the row gets a row of its own (and is cut by the renderer).

    Args:
        hints: (key display, description) pairs in display order.
        width: Cells per row; 0 or less puts everything on one row.
    """
    rows: list[list[tuple[str, str]]] = [[]]
    used = 0
    for key, description in hints:
        cells = len(key) + 1 + len(description)
        if rows[-1] and width > 0 and used + GAP + cells > width:
            rows.append([])
            used = 0
        used += cells + (GAP if rows[-1] else 0)
        rows[-1].append((key, description))
    return rows


class KeyHints(Widget):
    """Key hints for the screen it is on, as tall as the width requires."""

    COMPONENT_CLASSES = {"key-hints--key"}
    DEFAULT_CSS = """
    KeyHints { height: auto; padding: 0 1; background: $footer-background; color: $footer-description-foreground; }
    KeyHints > .key-hints--key { color: $footer-key-foreground; text-style: bold; }
    """

    def on_mount(self) -> None:
        """Follow focus changes: they change which bindings are active."""
        self.screen.bindings_updated_signal.subscribe(self, self._bindings_changed)

    def on_unmount(self) -> None:
        """Stop following the screen's bindings."""
        self.screen.bindings_updated_signal.unsubscribe(self)

    def _bindings_changed(self, screen: Screen) -> None:
        self.refresh(layout=True)

    def hints(self) -> list[tuple[str, str]]:
        """(key display, description) for each shown binding, one per action, then the command palette."""
        active = self.screen.active_bindings
        seen: set[str] = set()
        out = []
        for entry in active.values():
            binding = entry.binding
            if not binding.show or binding.action in seen:
                continue
            seen.add(binding.action)
            out.append((self.app.get_key_display(binding), binding.description))
        palette = active.get(self.app.COMMAND_PALETTE_BINDING)
        if self.app.ENABLE_COMMAND_PALETTE and palette is not None:
            out.append((self.app.get_key_display(palette.binding), "palette"))
        return out

    def _rows(self, width: int) -> list[list[tuple[str, str]]]:
        return pack_hints(self.hints(), width)

    def get_content_height(self, container, viewport, width: int) -> int:
        """As many rows as the hints need at this width."""
        return len(self._rows(width))

    def render(self) -> Text:
        """Draw the hints, keys in the footer's key colour."""
        key_style = self.get_component_rich_style("key-hints--key")
        out = Text(no_wrap=True, overflow="ellipsis")
        for r, row in enumerate(self._rows(self.content_size.width)):
            if r:
                out.append("\n")
            for i, (key, description) in enumerate(row):
                if i:
                    out.append(" " * GAP)
                out.append(key, key_style)
                out.append(f" {description}")
        return out
