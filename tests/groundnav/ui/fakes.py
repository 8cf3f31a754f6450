"""Test doubles for the TUI: a scripted session whose snapshot the test sets."""

from __future__ import annotations

from collections.abc import Callable

from groundnav.model.mission import Mission
from groundnav.ui.commands import Command
from groundnav.ui.session import DoneCallback, DownloadCallback, Outcome, ProgressCallback, UrgentEvent
from groundnav.ui.views import Snapshot


class ScriptedSession:
    """A session that returns `snap`, records requests and answers them at once with `outcome`."""

    def __init__(self, snap: Snapshot | None = None) -> None:
        self.snap = snap or Snapshot()
        self.commands: list[Command] = []
        self.uploads: list[Mission] = []
        self.param_sets: list[tuple[str, float]] = []
        self.outcome = Outcome(True, "ACCEPTED")
        self.download_result: Mission | None = None
        self.urgent: Callable[[UrgentEvent], None] | None = None
        self.closed = False
        self.vehicle_switches = 0

    def snapshot(self) -> Snapshot:
        return self.snap

    def set_urgent_handler(self, handler: Callable[[UrgentEvent], None]) -> None:
        self.urgent = handler

    def run_command(self, command: Command, done: DoneCallback) -> None:
        self.commands.append(command)
        done(self.outcome)

    def upload_mission(self, mission: Mission, progress: ProgressCallback, done: DoneCallback) -> None:
        self.uploads.append(mission)
        for i in range(len(mission.items)):
            progress((i + 1) / len(mission.items))
        done(self.outcome)

    def download_mission(self, progress: ProgressCallback, done: DownloadCallback) -> None:
        progress(1.0)
        done(self.outcome, self.download_result)

    def set_param(self, name: str, value: float, done: DoneCallback) -> None:
        self.param_sets.append((name, value))
        done(self.outcome)

    def next_vehicle(self) -> Outcome:
        self.vehicle_switches += 1
        return Outcome(True, f"following vehicle {self.vehicle_switches + 1}")

    def select_estimator(self, which: str) -> Outcome:
        return Outcome(False, "no estimator heard yet")

    def close(self) -> None:
        self.closed = True
