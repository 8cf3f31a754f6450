"""The groundnav Textual app: status line, link banner, four screens and the `:` command line.

The app never waits for the link: a fixed-schedule poll (10 Hz) copies one
`Snapshot` from the session into the widgets inside `batch_update()`, plots refresh at
half that rate, and urgent events (link lost/regained, failsafe messages) arrive as
messages posted from the link thread. Every key is a `Binding` with a description;
anything that can move motors goes through `widgets/confirm.py`.
"""

from __future__ import annotations

import asyncio
import math
import time
from dataclasses import replace
from pathlib import Path

from textual.app import App, ComposeResult
from textual.binding import Binding
from textual.keys import format_key
from textual.message import Message
from textual.suggester import SuggestFromList
from textual.widgets import ContentSwitcher, Input

from groundnav.model.mission import Mission
from groundnav.ui.commands import COMPLETIONS, Command, CommandError, parse_command
from groundnav.ui.completion import Completion, complete
from groundnav.ui.screens.fly import FlyPane
from groundnav.ui.screens.health import HealthPane
from groundnav.ui.screens.help import HelpScreen
from groundnav.ui.screens.params import ParamsPane
from groundnav.ui.screens.plan import PlanPane
from groundnav.ui.session import OfflineSession, Outcome, Session, UrgentEvent
from groundnav.ui.views import LINK_LOST, LogLine, MapView, Snapshot
from groundnav.ui.widgets.command_line import CommandLine
from groundnav.ui.widgets.confirm import ConfirmDialog
from groundnav.ui.widgets.key_hints import KeyHints
from groundnav.ui.widgets.link_banner import LinkBanner
from groundnav.ui.widgets.messages_log import MessagesLog
from groundnav.ui.widgets.status_line import StatusLine

#: Widget refresh period, s (10 Hz); plots refresh every `PLOT_EVERY` polls.
REFRESH_PERIOD_S = 0.1
PLOT_EVERY = 2
#: Behind schedule by more than this, the poll loop starts afresh instead of catching up, s.
MAX_CATCH_UP_S = 1.0
#: MAV_SEVERITY used for the ground station's own notes.
SEV_ERROR, SEV_WARNING, SEV_INFO = 3, 4, 6

PANES = ("fly", "plan", "health", "params")

#: NAV_DLL_ACT values (PX4): what the vehicle does when the ground station goes silent.
_DLL_ACTIONS = {1: "holds", 2: "returns to launch", 3: "lands"}

#: Confirmation questions for motor-moving commands.
_QUESTIONS = {
    "arm": "ARM the motors",
    "disarm": "DISARM the motors (in the air this drops the vehicle)",
    "takeoff": "TAKE OFF",
    "mission_start": "START the mission (the vehicle will fly it)",
}


class GroundnavApp(App[None]):
    """The terminal ground station.

    Args:
        session: The vehicle connection; `OfflineSession()` (planning only) when None.
        mission: A mission to open in the planner at start.
        mission_path: The file it came from (for saving).
        start_screen: "fly", "plan", "health" or "params".
        refresh_period_s: Poll period, s.
        notes: Lines shown in the messages log at start (hints).
        quit_stops_vehicle: True when quitting also ends the vehicle (the demo's simulator):
            the quit dialog says so instead of "the vehicle keeps flying".
    """

    CSS_PATH = "groundnav.tcss"
    TITLE = "groundnav"

    BINDINGS = [
        Binding("f1,1", "show_pane('fly')", "Fly", key_display="1"),
        Binding("f2,2", "show_pane('plan')", "Plan", key_display="2"),
        Binding("f3,3", "show_pane('health')", "Health", key_display="3"),
        Binding("f4,4", "show_pane('params')", "Params", key_display="4"),
        Binding("colon", "command_line", "Command"),
        Binding("f5", "next_vehicle", "Next vehicle", key_display="F5", show=False),
        Binding("f6", "next_estimator", "Next estimator (autopilot, companion)", key_display="F6", show=False),
        Binding("question_mark,f10", "help", "Help"),
        Binding("escape", "close_command_line", "Close command line", show=False),
    ]

    class Urgent(Message):
        """An urgent event from the link thread."""

        def __init__(self, event: UrgentEvent) -> None:
            super().__init__()
            self.event = event

    class CommandDone(Message):
        """A vehicle command finished (posted from the link thread)."""

        def __init__(self, command: Command, outcome: Outcome) -> None:
            super().__init__()
            self.command = command
            self.outcome = outcome

    def __init__(
        self,
        session: Session | None = None,
        mission: Mission | None = None,
        mission_path: Path | None = None,
        start_screen: str = "fly",
        refresh_period_s: float = REFRESH_PERIOD_S,
        notes: tuple[str, ...] = (),
        quit_stops_vehicle: bool = False,
    ) -> None:
        super().__init__()
        self.session: Session = session if session is not None else OfflineSession()
        self._initial_mission = mission
        self._initial_path = mission_path
        self._start_screen = start_screen
        self.refresh_period_s = refresh_period_s
        self._notes = notes
        self.quit_stops_vehicle = quit_stops_vehicle
        self.snapshot = Snapshot()
        self.polls = 0
        self._messages_seen = 0
        self._t0 = time.monotonic()
        self._last_link_state = ""
        self._pane_changed = True
        self._poll_failed = False
        #: (sysid, sync count) of the vehicle mission last offered to the planner (sync on connect).
        self._offered: tuple[int, int] = (0, 0)

    def compose(self) -> ComposeResult:
        """Status line and banner on top, the screens, the command line, the key hints (nothing overlaps)."""
        yield StatusLine(id="status")
        yield LinkBanner(id="banner")
        with ContentSwitcher(initial=self._start_screen, id="panes"):
            yield FlyPane(id="fly")
            yield PlanPane(id="plan")
            yield HealthPane(id="health")
            yield ParamsPane(id="params")
        yield CommandLine(
            self.complete_command_line,
            placeholder=": command (Tab completes, help for the list, Esc to close)",
            suggester=SuggestFromList(COMPLETIONS, case_sensitive=False),
            id="command-line",
            classes="hidden",
        )
        yield KeyHints(id="key-hints")

    def on_mount(self) -> None:
        """Open the initial mission, start the poll, focus the first screen."""
        # Held directly: while a dialog is on top, app.query_one would search the dialog.
        self.status_line = self.query_one(StatusLine)
        self.banner = self.query_one(LinkBanner)
        self.fly = self.query_one(FlyPane)
        self.plan = self.query_one(PlanPane)
        self.health = self.query_one(HealthPane)
        self.params = self.query_one(ParamsPane)
        self.messages_log = self.query_one("#fly-messages", MessagesLog)
        self.switcher = self.query_one(ContentSwitcher)
        self.command_input = self.query_one("#command-line", CommandLine)
        if self._initial_mission is not None:
            self.plan.set_mission(self._initial_mission, self._initial_path)
        for note in self._notes:
            self.log_note(note)
        self.session.set_urgent_handler(lambda event: self.post_message(self.Urgent(event)))
        self.run_worker(self._poll_loop(), name="poll", exclusive=True)
        self.action_show_pane(self._start_screen)

    # ----- the poll ---------------------------------------------------------------

    async def _poll_loop(self) -> None:
        """Poll on a fixed schedule; a tick delayed by a busy loop runs late rather than being
        dropped (as `set_interval` would), and a long stall resynchronises instead of bursting."""
        next_s = time.monotonic()
        while True:
            next_s += self.refresh_period_s
            await asyncio.sleep(max(0.0, next_s - time.monotonic()))
            if time.monotonic() - next_s > MAX_CATCH_UP_S:
                next_s = time.monotonic()
            self.poll()

    def poll(self) -> None:
        """Copy one snapshot from the session into the status line, the log and the visible screen.

        Hidden screens are not updated (switching to one polls at once); maps and plots
        refresh every `PLOT_EVERY` polls.
        """
        try:
            snap = self.session.snapshot()
        except Exception as exc:  # noqa: BLE001 - a bad decode must never take the ground station down
            if not self._poll_failed:
                self.log_note(f"telemetry decode failed, keeping the last view: {exc!r}", SEV_ERROR)
            self._poll_failed = True
            return
        self._poll_failed = False
        self.snapshot = snap
        self.polls += 1
        slow = self.polls % PLOT_EVERY == 0
        current = self.switcher.current
        with self.batch_update():
            self.status_line.status = snap.status
            self.status_line.mission_note = self.plan.upload_note
            self._show_link(snap.status.link_state, snap.status.heartbeat_age_s)
            new = snap.message_count - self._messages_seen
            if new > 0:
                self.messages_log.add(snap.messages[-new:])
                self._messages_seen = snap.message_count
            if snap.vehicle_mission_seq and (snap.status.sysid, snap.vehicle_mission_seq) != self._offered:
                self._offered = (snap.status.sysid, snap.vehicle_mission_seq)
                self.plan.offer_vehicle_mission(snap.status.sysid, snap.vehicle_mission)
            if current == "fly":
                self.fly.show(snap, self._fly_map(snap) if slow or self._pane_changed else None)
            elif current == "plan":
                self.plan.show_vehicle_item(snap.status.wp_current)
            elif current == "health":
                self.health.show(snap.health, plots=slow or self._pane_changed)
            elif current == "params":
                self.params.show(snap.params, snap.params_expected)
        self._pane_changed = False

    def _fly_map(self, snap: Snapshot) -> MapView:
        """The fly map: the session's map with the planner's waypoints, geofence and rally points
        when it has none (the planner holds the vehicle's after sync on connect or an upload)."""
        m = snap.map
        ref = (m.home_lat_deg, m.home_lon_deg) if math.isfinite(m.home_lat_deg) else None
        if not m.waypoints_ne_m:
            pts, radii = self.plan.editor.local_waypoints(ref)
            m = replace(m, waypoints_ne_m=pts, acceptance_radius_m=radii)
        if not (m.fence_polygons_ne_m or m.fence_circles_ne_m or m.rally_ne_m):
            m = replace(m, **self.plan.editor.local_fence_rally(ref))
        return m

    def _show_link(self, state: str, age_s: float) -> None:
        banner = self.banner
        banner.link_state = state
        if state == LINK_LOST:
            banner.heartbeat_age_s = age_s
        if state != self._last_link_state:
            if state == LINK_LOST:
                self.bell()
            self._last_link_state = state

    def on_groundnav_app_urgent(self, message: Urgent) -> None:
        """Show an urgent event now, without waiting for the poll."""
        event = message.event
        if event.link_state:
            self._show_link(event.link_state, self.snapshot.status.heartbeat_age_s)
            if event.line is not None:
                self.messages_log.add([event.line])
        elif event.line is not None:  # a failsafe-grade STATUSTEXT: the poll logs it, this makes it seen now
            self.bell()
            self.notify(event.line.text, title="vehicle", severity="error", timeout=10)

    def log_note(self, text: str, severity: int = SEV_INFO) -> None:
        """Add a ground-station note to the messages log."""
        line = LogLine(time.monotonic() - self._t0, severity, f"[gcs] {text}")
        self.messages_log.add([line])

    # ----- screens and the command line -----------------------------------------------

    def action_show_pane(self, name: str) -> None:
        """Switch to one of the four screens and focus it."""
        self.switcher.current = name
        self._pane_changed = True
        self.poll()
        if name == "plan":
            self.plan.table.focus()
        elif name == "params":
            self.params.query_one("#params-table").focus()
        elif name == "health":
            self.health.query_one("#health-left").focus()
        else:
            self.switcher.query_one(f"#{name}").focus()

    def action_next_vehicle(self) -> None:
        """Follow the next vehicle heard; the status line names it."""
        outcome = self.session.next_vehicle()
        self.log_note(outcome.text, SEV_INFO if outcome.ok else SEV_WARNING)
        self.poll()

    def action_next_estimator(self) -> None:
        """Follow the vehicle's next estimator; the status line names it."""
        self._report(self.session.select_estimator("next"))

    def _report(self, outcome: Outcome) -> None:
        self.log_note(outcome.text, SEV_INFO if outcome.ok else SEV_WARNING)
        if not outcome.ok:
            self.notify(outcome.text, severity="warning")
        self.poll()

    def action_command_line(self) -> None:
        """Open the `:` command line."""
        line = self.command_input
        line.remove_class("hidden")
        line.reset()
        line.focus()

    def complete_command_line(self, line: str) -> Completion:
        """Tab on the command line: parameter names come from the last downloaded list."""
        return complete(line, (p.name for p in self.snapshot.params))

    def action_close_command_line(self) -> None:
        """Close the command line without running anything."""
        line = self.command_input
        if not line.has_class("hidden"):
            line.add_class("hidden")
            self.action_show_pane(self.switcher.current or "fly")

    def on_input_submitted(self, event: Input.Submitted) -> None:
        """Run the typed command line."""
        if event.input.id != "command-line":
            return
        self.action_close_command_line()
        self.run_command_line(event.value)

    def on_fly_pane_command_requested(self, message: FlyPane.CommandRequested) -> None:
        """A flight key was pressed."""
        self.run_command_line(message.text)

    def run_command_line(self, text: str) -> Command | None:
        """Parse and run one command line; parse errors are reported, not raised."""
        try:
            command = parse_command(text)
        except CommandError as exc:
            self.notify(str(exc), severity="error")
            self.log_note(f"{text}: {exc}", SEV_ERROR)
            return None
        self.execute(command)
        return command

    def execute(self, command: Command) -> None:
        """Run a command, asking first when it can move motors."""
        if command.moves_motors:
            question = _QUESTIONS.get(command.action, command.text.upper())
            if command.action == "set_mode":
                question = f"Switch to {command.mode}"
            elif command.action == "wp_set":
                question = f"Make item {int(command.value)} the current item"
            self.push_screen(ConfirmDialog(question), lambda yes: self._confirmed(command, yes))
        else:
            self._dispatch(command)

    def _confirmed(self, command: Command, yes: bool | None) -> None:
        if yes:
            self._dispatch(command)
        else:
            self.log_note(f"{command.text}: cancelled", SEV_INFO)

    def _dispatch(self, command: Command) -> None:
        plan, params = self.plan, self.params
        action = command.action
        if action == "screen":
            self.action_show_pane(command.name)
        elif action == "help":
            self.action_help()
        elif action == "estimator":
            self._report(self.session.select_estimator(command.name))
        elif action == "wp_load":
            plan.open_path_asking(Path(command.path).expanduser(), lambda: self.action_show_pane("plan"))
        elif action == "wp_save":
            plan.save_path(Path(command.path).expanduser())
        elif action == "wp_changealt":
            n = plan.change_altitude(command.first, command.last, command.value)
            self.log_note(f"{command.text}: {n} item(s) changed")
        elif action in ("fence_zone", "fence_clear", "rally_add", "rally_clear"):
            plan.edit_fence_rally(command)
            self.action_show_pane("plan")
        elif action in ("fence_edit", "rally_edit"):
            plan.fence_command(command)
            self.action_show_pane("plan")
        elif action == "wp_upload":
            plan.action_upload()
        elif action == "wp_download":
            plan.action_download()
        elif action == "param_show":
            self.action_show_pane("params")
            params.search(command.name)
        elif action == "param_set":
            self.action_show_pane("params")
            params.request_set(command.name, command.value)
        elif action == "param_load":
            self.action_show_pane("params")
            params.load_path(Path(command.path).expanduser())
        elif action == "param_save":
            params.save_path(Path(command.path).expanduser())
        else:  # a vehicle command: arm, disarm, set_mode, takeoff, mission_start, wp_set, wp_clear, param_fetch
            self.log_note(f"{command.text}: sent")
            self.session.run_command(command, lambda outcome: self.post_message(self.CommandDone(command, outcome)))

    def on_groundnav_app_command_done(self, message: CommandDone) -> None:
        """Report a vehicle command's result."""
        outcome = message.outcome
        if message.command.action == "wp_clear" and outcome.ok:
            self.plan.vehicle_confirmed((), "clear")
        self.log_note(f"{message.command.text}: {outcome.text}", SEV_INFO if outcome.ok else SEV_ERROR)
        self.notify(f"{message.command.text}: {outcome.text}", severity="information" if outcome.ok else "error")

    def quit_warning(self) -> str:
        """What quitting now would do beyond closing the window ("" when nothing)."""
        status = self.snapshot.status
        lines = []
        if status.armed:
            where = f" at {self.snapshot.flight.alt_rel_m:.1f} m" if math.isfinite(self.snapshot.flight.alt_rel_m) else ""
            if self.quit_stops_vehicle:
                lines.append(f"The vehicle is ARMED{where} in {status.mode}. Quitting stops the simulator: the "
                             "flight ends where it is, nothing lands it. Land first (l on the fly screen) to end it on the ground.")
            else:
                lines.append(f"The vehicle is ARMED{where} in {status.mode}: it keeps flying that mode without a "
                             f"ground station, {self._link_loss_action()}.")
        if self.plan.transfer_busy:
            lines.append("A mission transfer is running: the vehicle keeps its old mission or a partial one.")
        unsaved = self.plan.discard_question()
        if unsaved:
            lines.append(f"Quitting discards {unsaved} (ctrl+s saves them).")
        return " ".join(lines)

    def _link_loss_action(self) -> str:
        """What the vehicle's link-loss failsafe will do, from its parameters when downloaded."""
        params = {p.name: p.value for p in self.snapshot.params}
        action = params.get("NAV_DLL_ACT")
        if action is None:
            return "until its data-link-loss failsafe (NAV_DLL_ACT) acts"
        what = _DLL_ACTIONS.get(int(action), f"action {int(action)}")
        if int(action) == 0:
            return "for good: its link-loss failsafe is off (NAV_DLL_ACT 0)"
        after = params.get("COM_DL_LOSS_T")
        return f"then {what} after {after:g} s (NAV_DLL_ACT {int(action)})" if after is not None else f"then {what} (NAV_DLL_ACT {int(action)})"

    async def action_quit(self) -> None:
        """Quit (ctrl+q); asks first, saying what happens, while armed, transferring or with unsaved edits."""
        warning = self.quit_warning()
        if warning:
            self.push_screen(ConfirmDialog("Quit the ground station", warning), lambda yes: self.exit() if yes else None)
        else:
            self.exit()

    def action_help(self) -> None:
        """Show every key binding and the command vocabulary."""
        groups = [
            ("Everywhere", _describe(self.BINDINGS) + [("ctrl+q", "Quit"), ("ctrl+p", "Command palette")]),
            ("Fly screen", _describe(FlyPane.BINDINGS)),
            ("Plan screen", _describe(PlanPane.BINDINGS) + [("arrows", "Move the cursor"), ("enter", "Edit cell"),
                             ("in fence mode (f)", "a: a vertex (or rally point) after the row, x: delete it, e / enter: "
                              "edit lat, lon, radius or altitude, shift+arrows: move it 1 m, t: keep in / out, u: undo")]),
            ("Health screen", [("pgup / pgdn / home / end / ↑ / ↓", "Scroll"), ("tab", "Next column")]),
            ("Params screen", _describe(ParamsPane.BINDINGS) + [("enter", "Edit value")]),
        ]
        self.push_screen(HelpScreen(groups))


def _describe(bindings: list[Binding]) -> list[tuple[str, str]]:
    """(keys as the user presses them, description): "?" and ":", not "question_mark" and "colon"."""
    return [(" / ".join(_key_name(k) for k in b.key.split(",")), b.description) for b in bindings if b.description]


def _key_name(key: str) -> str:
    *modifiers, base = key.split("+")
    return "+".join([*modifiers, format_key(base)])
