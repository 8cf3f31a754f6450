"""A text field whose editing keys act in the order they arrive, however fast.

Textual's `Input` inserts printable keys in its own key handler but runs its bound
keys (backspace, delete, arrows, home/end, enter) only once the key has bubbled up to
the app, a few message queues later. Keys that arrive together (tmux `send-keys`, a
paste-speed burst, a busy machine) are then applied out of order: "backspace 5 . 0"
on "6.5" can come out as "0" or "5." (Textualize/textual#6605). `EditField` runs
the field's own bindings inline, so what is typed is what is sent.
"""

from __future__ import annotations

from textual import events
from textual.widgets import Input


class EditField(Input):
    """An `Input` that applies its own key bindings in arrival order."""

    async def _on_key(self, event: events.Key) -> None:
        for binding in self._bindings.key_to_bindings.get(event.key, ()):
            if not binding.priority and await self.app.run_action(binding.action, self):
                event.stop()
                event.prevent_default()
                return
        await super()._on_key(event)
