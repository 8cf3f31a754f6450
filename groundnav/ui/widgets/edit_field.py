"""Keys act in the order they arrive, however fast: a text field, and tables that open one.

Textual's `Input` inserts printable keys in its own key handler but runs its bound
keys (backspace, delete, arrows, home/end, enter) only once the key has bubbled up to
the app, a few message queues later. Keys that arrive together (tmux `send-keys`, a
paste-speed burst, a busy machine) are then applied out of order: "backspace 5 . 0"
on "6.5" can come out as "0" or "5." (Textualize/textual#6605). `EditField` runs
the field's own bindings inline, so what is typed is what is sent.

The same holds one step earlier: "e" on a table opens an edit field, but the keys typed
right after it are already queued for the table. `KeysInOrder` (for the widget that
has focus before the field opens) runs key bindings when the key arrives, not after it
bubbled, and hands keys still queued for it to the field that took the focus meanwhile.
"""

from __future__ import annotations

from textual import events
from textual.widget import Widget
from textual.widgets import Input


class EditField(Input):
    """An `Input` that applies its own key bindings in arrival order.

    Opened by code (an edit key), it should be created with ``select_on_focus=False`` and
    its text selected by `open`: Textual selects on the Focus event, which is handled later
    than keys handed over by `KeysInOrder` and would select what was already typed.
    """

    async def _on_key(self, event: events.Key) -> None:
        # Textual then calls Input._on_key (printable keys) unless a binding took the key.
        await self._run_own_binding(event)

    async def _run_own_binding(self, event: events.Key) -> bool:
        for binding in self._bindings.key_to_bindings.get(event.key, ()):
            if not binding.priority and await self.app.run_action(binding.action, self):
                event.stop()
                event.prevent_default()
                return True
        return False

    def open(self, value: str) -> None:
        """Show the field with `value` selected (typing replaces it) and give it the focus now."""
        self.value = value
        self.select_all()
        self.remove_class("hidden")
        self.screen.set_focus(self)

    async def take_key(self, event: events.Key) -> None:
        """Apply a key that was queued for another widget when this field took the focus."""
        if await self._run_own_binding(event):
            return
        await Input._on_key(self, event)  # a printable key: typed into the field
        if not event._stop_propagation:  # not the field's key (Esc, ctrl+s): the bindings around it
            await self.app._check_bindings(event.key)


class KeysInOrder:
    """A mixin for a focusable widget whose keys can open an `EditField` (a table): put it first,
    ``class MissionTable(KeysInOrder, DataTable)``.

    Its key bindings (and those of its screen, up the chain) run when the key arrives
    here, and a key still queued here after focus moved to an `EditField` goes there.
    """

    async def _on_key(self: Widget, event: events.Key) -> None:  # type: ignore[misc]
        focused = self.screen.focused
        if focused is not self and isinstance(focused, EditField):
            event.stop()
            event.prevent_default()
            await focused.take_key(event)
            return
        if await self.app._check_bindings(event.key):
            event.stop()
            event.prevent_default()
