"""The link-loss banner: shown while the link is lost, gone when it is back; never modal."""

from __future__ import annotations

import math

from rich.text import Text
from textual.reactive import reactive
from textual.widget import Widget

from groundnav.ui.views import LINK_LOST


class LinkBanner(Widget):
    """A red one-line banner visible only while the vehicle's heartbeat is missing.

    It takes no focus and has no close button: it disappears by itself on regain.
    """

    DEFAULT_CSS = """
    LinkBanner { height: 1; display: none; background: $error; color: $text; text-style: bold; }
    LinkBanner.-lost { display: block; }
    """

    link_state: reactive[str] = reactive("offline")
    heartbeat_age_s: reactive[float] = reactive(math.nan)

    def watch_link_state(self, state: str) -> None:
        """Show or hide the banner as the link state changes."""
        self.set_class(state == LINK_LOST, "-lost")

    def render(self) -> Text:
        """Draw the banner text, in its shorter wording when the full one does not fit."""
        return Text(banner_text(self.heartbeat_age_s, self.size.width), no_wrap=True, overflow="ellipsis")


def banner_text(heartbeat_age_s: float, width: int = 0) -> str:
    """The banner's words: the full sentence, or a shorter one that fits `width` cells (0: no limit)."""
    known = math.isfinite(heartbeat_age_s)
    age = f" (no heartbeat for {heartbeat_age_s:.0f} s)" if known else ""
    full = f" COMMUNICATION LOST{age} - the vehicle runs its own failsafe; waiting for the link "
    if not width or len(full) <= width:
        return full
    age = f" (no heartbeat {heartbeat_age_s:.0f} s)" if known else ""
    return f" COMMUNICATION LOST{age} - vehicle on its own failsafe; waiting "
