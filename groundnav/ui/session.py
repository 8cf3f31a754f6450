"""What the TUI needs from a vehicle connection, and the offline (planning-only) session.

The app talks to a `Session` only: `snapshot()` at its fixed refresh, and requests whose
results come back through callbacks that may run on any thread (the app turns them
into messages with the thread-safe `post_message`, so the link never waits for the
screen). `groundnav/ui/live.py` implements it on the ground-station core; tests use
scripted sessions with frozen data.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from groundnav.model.mission import Mission
from groundnav.ui.commands import Command
from groundnav.ui.views import LogLine, Snapshot

NOT_CONNECTED = "no vehicle connected (planning only)"


@dataclass(frozen=True)
class Outcome:
    """The end of a request: success and the vehicle's answer, verbatim where there is one."""

    ok: bool
    text: str


@dataclass(frozen=True)
class UrgentEvent:
    """Something the screen must show now, not at the next poll.

    Attributes:
        link_state: New link state (`views.LINK_*`), or "" when unchanged.
        line: A message for the log (failsafe, link lost/regained), or None.
    """

    link_state: str = ""
    line: LogLine | None = None


ProgressCallback = Callable[[float], None]
DoneCallback = Callable[[Outcome], None]
DownloadCallback = Callable[[Outcome, Mission | None], None]


class Session(Protocol):
    """A vehicle connection as the TUI sees it."""

    def snapshot(self) -> Snapshot:
        """Everything the screens show, as of now; cheap, never blocks on the link."""

    def set_urgent_handler(self, handler: Callable[[UrgentEvent], None]) -> None:
        """Register the callback for urgent events (called from any thread)."""

    def run_command(self, command: Command, done: DoneCallback) -> None:
        """Send a vehicle command (arm, set_mode, takeoff, ...) and report its ACK."""

    def upload_mission(self, mission: Mission, progress: ProgressCallback, done: DoneCallback) -> None:
        """Upload a mission; progress is the fraction of items sent (0..1)."""

    def download_mission(self, progress: ProgressCallback, done: DownloadCallback) -> None:
        """Download the vehicle's mission."""

    def set_param(self, name: str, value: float, done: DoneCallback) -> None:
        """Set a parameter; done reports the vehicle's PARAM_VALUE echo."""

    def next_vehicle(self) -> Outcome:
        """Follow the next vehicle heard (by system id, wrapping round)."""

    def select_estimator(self, which: str) -> Outcome:
        """Follow one of the vehicle's estimators: ``next``, ``autopilot``, ``companion`` or a component id."""

    def close(self) -> None:
        """Stop the link and every thread the session started."""


class OfflineSession:
    """No vehicle: planning works, vehicle requests fail with a clear reason."""

    def snapshot(self) -> Snapshot:
        """An empty snapshot with the link marked offline."""
        return Snapshot()

    def set_urgent_handler(self, handler: Callable[[UrgentEvent], None]) -> None:
        """Nothing urgent ever happens offline."""

    def run_command(self, command: Command, done: DoneCallback) -> None:
        """Refuse: no vehicle."""
        done(Outcome(False, NOT_CONNECTED))

    def upload_mission(self, mission: Mission, progress: ProgressCallback, done: DoneCallback) -> None:
        """Refuse: no vehicle."""
        done(Outcome(False, NOT_CONNECTED))

    def download_mission(self, progress: ProgressCallback, done: DownloadCallback) -> None:
        """Refuse: no vehicle."""
        done(Outcome(False, NOT_CONNECTED), None)

    def set_param(self, name: str, value: float, done: DoneCallback) -> None:
        """Refuse: no vehicle."""
        done(Outcome(False, NOT_CONNECTED))

    def next_vehicle(self) -> Outcome:
        """Refuse: no vehicle."""
        return Outcome(False, NOT_CONNECTED)

    def select_estimator(self, which: str) -> Outcome:
        """Refuse: no vehicle."""
        return Outcome(False, NOT_CONNECTED)

    def close(self) -> None:
        """Nothing to stop."""
