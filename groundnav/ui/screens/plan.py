"""The plan screen: keyboard waypoint table, map preview, files, upload and download.

Works with no vehicle connected. The mission lives in a `MissionEditor`; the table,
the map and the summary are redrawn from it after every edit. In fence mode (f) the
table lists the geofence vertices, circles and rally points instead, and the same
keys add, delete, edit and move those (`groundnav.ui.fence_edit`), undo included.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

from rich.text import Text
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.message import Message
from textual.widgets import Input, Label, ProgressBar, Static

from groundnav.formats.errors import read_error_text
from groundnav.formats.mission_file import load_mission, save_mission
from groundnav.model.mission import (
    DEFAULT_ACCEPTANCE_RADIUS_M,
    Mission,
    MissionItem,
    MissionValidationError,
    planned_home,
)
from groundnav.ui import fence_edit
from groundnav.ui.commands import Command
from groundnav.ui.mission_edit import COLUMN_BY_FIELD, CellError, MissionEditor, column_label, is_positional
from groundnav.ui.session import Outcome
from groundnav.ui.views import MapView
from groundnav.ui.widgets.confirm import ConfirmDialog
from groundnav.ui.widgets.edit_field import EditField
from groundnav.ui.widgets.fence_table import FenceTable
from groundnav.ui.widgets.file_picker import FilePicker
from groundnav.ui.widgets.local_map import LocalMap
from groundnav.ui.widgets.mission_table import MissionTable
from groundnav.ui.widgets.status_line import format_flight_time

MISSION_SUFFIXES = (".plan", ".waypoints", ".txt")


class PlanPane(Vertical):
    """The mission planner. Keys act on the item (or range) under the cursor."""

    BINDINGS = [
        Binding("a", "add", "Add"),
        Binding("i,insert", "insert", "Insert after"),
        Binding("x,delete", "delete", "Delete"),
        Binding("shift+up,alt+up", "move(-1)", "Move up"),
        Binding("shift+down,alt+down", "move(1)", "Move down"),
        Binding("shift+left,alt+left", "nudge(0, -1)", "Fence: move 1 m west", show=False),
        Binding("shift+right,alt+right", "nudge(0, 1)", "Fence: move 1 m east", show=False),
        Binding("e", "edit", "Edit cell"),
        Binding("f", "toggle_fence", "Fence/rally"),
        Binding("t", "toggle_inclusion", "Fence: keep in / keep out", show=False),
        Binding("X", "delete_zone", "Fence: delete the whole zone", show=False),
        Binding("v", "select_range", "Select range"),
        Binding("c", "change_alt", "Range altitude"),
        Binding("u,ctrl+z", "undo", "Undo"),
        Binding("H", "edit_home", "Planned home"),
        Binding("ctrl+o", "open", "Open"),
        Binding("ctrl+s", "save", "Save"),
        Binding("ctrl+w", "upload", "Upload"),
        Binding("ctrl+r", "download", "Download"),
        Binding("escape", "cancel", "Cancel", show=False),
    ]

    class TransferProgress(Message):
        """Upload/download progress, fraction 0..1 (posted from the link thread)."""

        def __init__(self, fraction: float) -> None:
            super().__init__()
            self.fraction = fraction

    class TransferDone(Message):
        """Upload/download finished with the vehicle's result; `mission` for a download."""

        def __init__(self, what: str, outcome: Outcome, mission: Mission | None = None) -> None:
            super().__init__()
            self.what = what
            self.outcome = outcome
            self.mission = mission

    def __init__(self, start_dir: Path | None = None, **kwargs) -> None:
        super().__init__(**kwargs)
        self.editor = MissionEditor()
        self.start_dir = start_dir or Path.cwd()
        #: The mission as each file (None: the unsaved plan) was last read or written: the plan
        #: is dirty when it differs from its file's.
        self._on_disk: dict[Path | None, Mission] = {None: self.editor.mission}
        #: Where this session last saved, the save dialog's default; None until a save.
        self.saved_to: Path | None = None
        #: (row, field) -> (text the user typed that is not a value, why).
        self.rejected: dict[tuple[int, str], tuple[str, str]] = {}
        self.range_anchor: int | None = None
        self._edit: tuple[str, int, str] | None = None  # (kind, row, field)
        self.transfer_busy = False
        self._shown_range: tuple[int, int] | None = None
        #: The vehicle's current item (MISSION_CURRENT seq), -1 when unknown.
        self.vehicle_item = -1
        #: The items the vehicle last confirmed holding, and how ("upload", "download", "clear");
        #: None until one of those succeeds (the vehicle's mission is unknown).
        self.vehicle_items: tuple[MissionItem, ...] | None = None
        self.vehicle_items_by = ""
        self._uploading: tuple[MissionItem, ...] = ()
        #: How the plan differs from the vehicle's mission ("" when they match), kept by `refresh_view`.
        self.upload_note = ""
        #: The table lists the fence and rally points (f) instead of the mission items.
        self.fence_mode = False

    def compose(self) -> ComposeResult:
        """Summary, table and map side by side, error line, edit field, transfer bar."""
        yield Static(id="plan-summary")
        with Horizontal(id="plan-body"):
            yield MissionTable(id="plan-table")
            yield FenceTable(id="plan-fence", classes="hidden")
            yield LocalMap(id="plan-map")
        yield Static(id="plan-error")
        yield EditField(id="plan-edit", classes="hidden", select_on_focus=False)
        with Horizontal(id="plan-transfer"):
            yield ProgressBar(total=1.0, show_eta=False, id="plan-progress")
            yield Label("no transfer yet", id="plan-result")

    def on_mount(self) -> None:
        """Draw the empty plan."""
        self.refresh_view()

    @property
    def path(self) -> Path | None:
        """The file the plan belongs to (None: not saved yet); undo restores it with the items."""
        return self.editor.source

    @property
    def dirty(self) -> bool:
        """True when the plan differs from what its file holds (always, for an unsaved non-empty plan)."""
        return self._on_disk.get(self.path) != self.editor.mission

    # ----- drawing -------------------------------------------------------------

    @property
    def table(self) -> MissionTable:
        """The waypoint table."""
        return self.query_one(MissionTable)

    @property
    def fence_table(self) -> FenceTable:
        """The fence and rally table (shown in fence mode)."""
        return self.query_one(FenceTable)

    def selected_range(self) -> tuple[int, int] | None:
        """Inclusive row range between the range anchor and the cursor, or None."""
        if self.range_anchor is None:
            return None
        row = self.table.cursor_coordinate.row
        return (min(self.range_anchor, row), max(self.range_anchor, row))

    def sync_note(self) -> str:
        """How the plan differs from what the vehicle last confirmed, "" when it is the same.

        Only the items count: the planned home is never uploaded.
        """
        if self.vehicle_items is None:
            return "not uploaded" if self.editor.items else ""
        if self.editor.items == self.vehicle_items:
            return ""
        if self.vehicle_items_by == "clear":
            return "not uploaded (vehicle mission cleared)"
        return f"modified since {self.vehicle_items_by}"

    def vehicle_confirmed(self, items: tuple[MissionItem, ...], how: str) -> None:
        """Record what the vehicle now holds after a successful upload, download or clear."""
        self.vehicle_items = items
        self.vehicle_items_by = how
        self.refresh_view()

    def refresh_view(self) -> None:
        """Redraw table, map, summary and the error line from the editor."""
        self.upload_note = self.sync_note()
        problems = self.editor.problems()
        typed = {cell: text for cell, (text, _) in self.rejected.items()}
        self._shown_range = self.selected_range()
        self.table.show(self.editor.items, problems, typed, self._shown_range, self.vehicle_item)
        if self.fence_mode:
            self.fence_table.show(fence_edit.rows(self.editor.mission.fence, self.editor.mission.rally))
        pts, radii = self.editor.local_waypoints()
        self.query_one(LocalMap).view = MapView(waypoints_ne_m=pts, acceptance_radius_m=radii,
                                                **self.editor.local_fence_rally())  # fmt: skip
        self.query_one("#plan-summary", Static).update(self.summary_text())
        error = self.query_one("#plan-error", Static)
        lines = self.problem_lines(problems)
        if lines:
            more = f" (+{len(lines) - 3} more)" if len(lines) > 3 else ""
            error.update(Text(f"{len(lines)} problem(s): " + "; ".join(lines[:3]) + more, "bold red"))
        else:
            error.update(Text("mission valid", "green"))

    def problem_lines(self, problems: list[MissionValidationError] | None = None) -> list[str]:
        """Every reason the plan cannot be saved or uploaded: cells holding text that is not a
        value (the mission still has the old value there), then the mission's validation problems."""
        lines = [f"item {row}, {self._field_label(row, field)}: {reason}" for (row, field), (_, reason) in self.rejected.items()]
        return lines + [str(p) for p in (self.editor.problems() if problems is None else problems)]

    def _field_label(self, row: int, field: str) -> str:
        command = self.editor.items[row].command if 0 <= row < len(self.editor.items) else None
        return column_label(command, field)

    def _refuse_if_invalid(self, what: str) -> bool:
        """Report and return True when the plan has problems: an invalid plan is never saved or sent."""
        lines = self.problem_lines()
        if lines:
            self._error(f"not {what}: fix {len(lines)} problem(s) first - {lines[0]}")
        return bool(lines)

    def show_vehicle_item(self, seq: int) -> None:
        """Mark the item the vehicle is flying to (from the poll); redraws only on change."""
        if seq != self.vehicle_item:
            self.vehicle_item = seq
            self.refresh_view()

    def summary_text(self) -> Text:
        """Upload state, file, planned home, totals, default radius (wraps at narrow widths)."""
        m = self.editor.mission
        stats = self.editor.stats()
        out = Text()
        if self.upload_note:
            out.append(f"● {self.upload_note}", "bold black on yellow")
            out.append("  ")
        elif self.vehicle_items is not None:
            out.append("✓ on vehicle", "bold green")
            out.append("  ")
        name = self.path.name if self.path else "(unsaved plan)"
        out.append(name + ("*" if self.dirty else ""), "bold")
        home = m.planned_home
        if home is None:
            out.append("  home: not set (H)", "yellow")
        else:
            out.append(f"  home {home.lat_deg:.7f} {home.lon_deg:.7f} {home.alt_m:.1f} m AMSL")
        out.append(f"  {len(m.items)} items")
        if stats.bad_item is not None:
            out.append(f"  distance and time: item {stats.bad_item} is not on Earth (fix its lat/lon)", "bold red")
        else:
            lo, hi = stats.speeds_mps
            speed = f"{m.meta.hover_speed_mps:g}" if not math.isfinite(lo) else f"{lo:g}" if lo == hi else f"{lo:g}-{hi:g}"
            out.append(f"  {stats.distance_m:.0f} m  ~{format_flight_time(stats.time_s)} at {speed} m/s")
        out.append(f"  default accept {DEFAULT_ACCEPTANCE_RADIUS_M:g} m")
        return out

    def _after_edit(self, cursor_row: int | None = None) -> None:
        self.refresh_view()
        if cursor_row is not None and self.editor.items:
            self.table.move_cursor(row=cursor_row)

    # ----- mission replacement (files, downloads) -------------------------------

    def set_mission(self, mission: Mission, path: Path | None, dirty: bool = False) -> None:
        """Show a mission from a file or the vehicle (undoable: undo brings back the previous file too)."""
        self.editor.load(mission, path)
        if not dirty:
            self._on_disk[path] = mission
        self.rejected.clear()
        self.range_anchor = None
        self.refresh_view()

    def offer_vehicle_mission(self, sysid: int, mission: Mission) -> None:
        """Show the mission, geofence and rally points a vehicle was found holding (sync on connect).

        An empty planner takes them at once; a plan with items, a fence or rally points of its
        own (saved or not) is replaced only when the user says yes; a vehicle holding nothing
        replaces nothing.
        """
        plan = self.editor.mission
        if (mission.items, mission.fence, mission.rally) == (plan.items, plan.fence, plan.rally):
            self.vehicle_confirmed(mission.items, "download")
            return
        if not (mission.items or mission.fence or mission.rally):
            return
        home = plan.planned_home
        holds = _holding(mission)

        def load(yes: bool = True) -> None:
            if not yes:
                self.app.log_note(f"vehicle {sysid}'s {holds} not loaded; ctrl+r downloads it", 6)
                return
            self.vehicle_items, self.vehicle_items_by = mission.items, "download"
            self.set_mission(replace(mission, planned_home=home), None, dirty=True)
            self.app.log_note(f"vehicle {sysid} holds {holds}: loaded into the planner", 6)

        if not (plan.items or plan.fence or plan.rally):
            load()
            return
        what = self.discard_question() or f"the plan's {_holding(plan)}"
        self.app.push_screen(
            ConfirmDialog(f"Vehicle {sysid} holds {holds}: load it, replacing {what}",
                          "n keeps the plan (ctrl+r downloads the vehicle's later)."),
            load)  # fmt: skip

    def open_path(self, path: Path) -> bool:
        """Load a mission file into the planner; errors go to the error line."""
        try:
            mission = load_mission(path)
        except (OSError, ValueError) as exc:
            self._error(read_error_text(path, exc))
            return False
        self.set_mission(mission, path)
        self.app.notify(f"opened {path} ({len(mission.items)} items)")
        return True

    def save_path(self, path: Path) -> bool:
        """Save the planner's mission to a file (.plan or .waypoints by suffix); refused while it has problems."""
        if self._refuse_if_invalid("saved"):
            return False
        try:
            save_mission(self.editor.mission, path)
        except (OSError, ValueError) as exc:
            self._error(f"cannot save {path}: {exc}")
            return False
        self.editor.rename(path)
        self._on_disk[path] = self.editor.mission
        self.saved_to = path
        self.refresh_view()
        self.app.notify(f"saved {path}")
        return True

    def change_altitude(self, first: int, last: int, alt_m: float) -> int:
        """Set the altitude of items first..last; returns how many changed."""
        try:
            n = self.editor.set_altitude(first, last, alt_m)
        except CellError as exc:
            self._error(str(exc))
            return 0
        self.range_anchor = None
        self._after_edit()
        return n

    def edit_fence_rally(self, command: Command) -> None:
        """`fence circle|square|clear`, `rally add|clear`: at the selected item (else the planned home)."""
        editor = self.editor
        if command.action == "fence_clear":
            editor.edit_fence_rally(None, editor.mission.rally)
        elif command.action == "rally_clear":
            editor.edit_fence_rally(editor.mission.fence, None)
        else:
            row = self.table.cursor_coordinate.row if editor.items else -1
            at = editor.items[row] if 0 <= row < len(editor.items) and is_positional(editor.items[row]) else None
            at = at or editor.mission.planned_home
            if at is None:
                self._error(f"{command.text}: select a waypoint (or set the planned home) to place it at")
                return
            if command.action == "rally_add":
                alt = command.value if math.isfinite(command.value) else (at.alt_m if at is not editor.mission.planned_home else 10.0)
                editor.add_rally(at.lat_deg, at.lon_deg, alt)
            else:
                editor.add_fence_zone(command.name, at.lat_deg, at.lon_deg, command.value, command.mode == "in")
        self._after_edit()

    def _error(self, text: str) -> None:
        self.query_one("#plan-error", Static).update(Text(text, "bold red"))
        self.app.notify(text, severity="error")

    # ----- key actions ----------------------------------------------------------

    def action_add(self) -> None:
        """Append a waypoint 10 m north of the last one (fence mode: a vertex or rally point after the row)."""
        if self.fence_mode:
            ref = self.fence_table.cursor_ref
            if ref is None:
                self._error("no fence yet: fence square SIDE_M, fence circle RADIUS_M or rally add make one")
                return
            made: list[fence_edit.FenceRef] = []

            def insert(fence, rally):
                values, new = fence_edit.insert_after(fence, rally, ref)
                made.append(new)
                return values

            self._fence_edit(insert, lambda: made[0])
            return
        self._after_edit(self.editor.add())

    def action_insert(self) -> None:
        """Insert a waypoint after the cursor row."""
        row = self.table.cursor_coordinate.row if self.editor.items else -1
        self._after_edit(self.editor.insert_after(row))

    def action_delete(self) -> None:
        """Delete the item under the cursor (fence mode: the vertex, circle or rally point)."""
        if self.fence_mode:
            ref = self.fence_table.cursor_ref
            if ref is not None:
                self._fence_edit(lambda fence, rally: fence_edit.delete(fence, rally, ref))
            return
        row = self.table.cursor_coordinate.row
        if self.editor.delete(row):
            self.rejected = {k: v for k, v in self.rejected.items() if k[0] != row}
            self._after_edit(min(row, len(self.editor.items) - 1))

    def action_move(self, delta: int) -> None:
        """Move the item under the cursor up or down (fence mode: the vertex or point 1 m north or south)."""
        if self.fence_mode:
            self.action_nudge(-delta, 0)
            return
        row = self.table.cursor_coordinate.row
        to = self.editor.move(row, delta)
        if to != row:
            self._after_edit(to)

    def action_nudge(self, north: int, east: int) -> None:
        """Fence mode: move the vertex, circle centre or rally point under the cursor by `NUDGE_M` steps."""
        ref = self.fence_table.cursor_ref if self.fence_mode else None
        if ref is None:
            return
        step = fence_edit.NUDGE_M
        self._fence_edit(lambda fence, rally: fence_edit.nudge(fence, rally, ref, north * step, east * step), lambda: ref)

    def action_toggle_fence(self) -> None:
        """Show the fence and rally points in the table instead of the mission items, or back."""
        if self._edit is not None:
            self._close_editor()
        self.fence_mode = not self.fence_mode
        self.range_anchor = None
        self.table.set_class(self.fence_mode, "hidden")
        self.fence_table.set_class(not self.fence_mode, "hidden")
        (self.fence_table if self.fence_mode else self.table).focus()
        self.refresh_view()

    def action_toggle_inclusion(self) -> None:
        """Fence mode: make the zone under the cursor keep-out if it was keep-in, and back."""
        ref = self.fence_table.cursor_ref if self.fence_mode else None
        if ref is not None:
            self._fence_edit(lambda fence, rally: fence_edit.set_inclusion(fence, rally, ref, None), lambda: ref)

    def action_delete_zone(self) -> None:
        """Fence mode: delete the whole polygon (or circle, or rally point) under the cursor."""
        ref = self.fence_table.cursor_ref if self.fence_mode else None
        if ref is not None:
            zone = fence_edit.FenceRef(ref.kind, ref.zone)
            self._fence_edit(lambda fence, rally: fence_edit.delete(fence, rally, zone))

    def _fence_edit(self, edit, cursor: Callable[[], fence_edit.FenceRef] | None = None) -> bool:
        """Apply one fence operation (undoable); a refusal goes to the error line. ``cursor`` gives
        the row to put the cursor on afterwards."""
        try:
            self.editor.edit_fence(edit)
        except fence_edit.FenceEditError as exc:
            self._error(str(exc))
            return False
        self.refresh_view()
        if cursor is not None and self.fence_mode:
            self.fence_table.select_ref(cursor())
        return True

    def fence_command(self, command: Command) -> None:
        """`fence move|delete|insert|in|out|toggle|radius REF ...`, `rally move|alt|delete REF ...`."""
        try:
            ref = fence_edit.parse_ref(command.name)
        except fence_edit.FenceEditError as exc:
            self._error(f"{command.text}: {exc}")
            return
        kind = "rally" if command.action.startswith("rally") else "fence"
        if (ref.kind == "rally") != (kind == "rally"):
            self._error(f"{command.text}: {ref.text} is {'a rally point' if ref.kind == 'rally' else 'a fence row'}: use {'rally' if ref.kind == 'rally' else 'fence'} ...")
            return
        op = command.mode

        def edit(fence, rally):
            if op == "move":
                return fence_edit.move_to(fence, rally, ref, command.value, command.value2)
            if op == "delete":
                return fence_edit.delete(fence, rally, ref)
            if op == "insert":
                return fence_edit.insert_after(fence, rally, ref)[0]
            if op in ("in", "out", "toggle"):
                return fence_edit.set_inclusion(fence, rally, ref, None if op == "toggle" else op == "in")
            return fence_edit.set_size(fence, rally, ref, command.value)  # radius, alt

        if self._fence_edit(edit) and not self.fence_mode:
            self.action_toggle_fence()

    def action_undo(self) -> None:
        """Undo the last edit."""
        if self.editor.undo():
            self.rejected.clear()
            self._after_edit()
        else:
            self.app.notify("nothing to undo")

    def action_select_range(self) -> None:
        """Start (or end) a row range at the cursor for a range edit."""
        if self.fence_mode:
            return
        self.range_anchor = None if self.range_anchor is not None else self.table.cursor_coordinate.row
        self.refresh_view()

    def on_data_table_cell_highlighted(self, event: MissionTable.CellHighlighted) -> None:
        """Keep the range highlight and the column labels following the cursor (of the waypoint table:
        the fence table's cursor changes neither, and redrawing for it would move it again)."""
        if event.data_table is not self.table:
            return
        items = self.editor.items
        command = items[event.coordinate.row].command if 0 <= event.coordinate.row < len(items) else None
        if self.selected_range() != self._shown_range or command != self.table.header_command:
            self.refresh_view()

    def _open_editor(self, kind: str, row: int, field: str, prompt: str, value: str) -> None:
        self._edit = (kind, row, field)
        edit = self.query_one("#plan-edit", Input)
        edit.placeholder = prompt
        edit.border_title = prompt
        edit.open(value)

    def action_edit(self) -> None:
        """Edit the cell under the cursor."""
        if self.fence_mode:
            if self.fence_table.cursor_ref is not None:
                self.on_fence_table_edit_requested(FenceTable.EditRequested(self.fence_table.cursor_coordinate.row, self.fence_table.cursor_field))
            return
        if self.editor.items:
            self.on_mission_table_edit_requested(MissionTable.EditRequested(self.table.cursor_coordinate.row, self.table.cursor_field))

    def on_mission_table_edit_requested(self, event: MissionTable.EditRequested) -> None:
        """Open the edit field on a cell, pre-filled with its value (or the rejected text)."""
        column = COLUMN_BY_FIELD[event.field]
        rejected = self.rejected.get((event.row, event.field))
        current = rejected[0] if rejected else column.fmt(getattr(self.editor.items[event.row], event.field))
        self._open_editor("cell", event.row, event.field, f"item {event.row} {self._field_label(event.row, event.field)} (Enter to set, Esc to cancel)", current)

    def on_fence_table_edit_requested(self, event: FenceTable.EditRequested) -> None:
        """Edit a fence cell: lat/lon move the point, radius/alt set the size, the zone toggles keep in/out."""
        rows = self.fence_table.fence_rows
        if not 0 <= event.row < len(rows):
            return
        row = rows[event.row]
        if event.field == "zone":
            if row.ref.kind != "rally":
                self.action_toggle_inclusion()
            return
        if event.field == "size" and row.ref.kind == "polygon":
            self._error(f"{row.ref.text} is a polygon vertex: it has no radius or altitude")
            return
        value = {"lat": f"{row.lat_deg:.7f}", "lon": f"{row.lon_deg:.7f}", "size": f"{row.size:g}"}[event.field]
        label = {"lat": "latitude deg", "lon": "longitude deg", "size": "radius m" if row.ref.kind == "circle" else "altitude m above home"}
        self._open_editor("fence", event.row, event.field, f"{row.ref.text} {label[event.field]} (Enter to set, Esc to cancel)", value)

    def _set_fence_cell(self, row: int, field: str, text: str) -> None:
        rows = self.fence_table.fence_rows
        if not 0 <= row < len(rows):
            return
        fence_row = rows[row]
        ref = fence_row.ref
        try:
            value = float(text)
        except ValueError:
            self._error(f"{ref.text}: {text!r} is not a number")
            return
        if field == "size":
            self._fence_edit(lambda f, r: fence_edit.set_size(f, r, ref, value), lambda: ref)
            return
        lat, lon = (value, fence_row.lon_deg) if field == "lat" else (fence_row.lat_deg, value)
        self._fence_edit(lambda f, r: fence_edit.move_to(f, r, ref, lat, lon), lambda: ref)

    def action_change_alt(self) -> None:
        """Ask for an altitude for the selected range (or the cursor row)."""
        if not self.editor.items or self.fence_mode:
            return
        first, last = self.selected_range() or (self.table.cursor_coordinate.row,) * 2
        self._open_editor("alt", first, str(last), f"altitude m for items {first}..{last}", "")

    def action_edit_home(self) -> None:
        """Edit the planned home as "lat lon alt_amsl"."""
        home = self.editor.mission.planned_home
        value = f"{home.lat_deg:.7f} {home.lon_deg:.7f} {home.alt_m:.1f}" if home else ""
        self._open_editor("home", -1, "", "planned home: lat_deg lon_deg alt_amsl_m", value)

    def action_cancel(self) -> None:
        """Close the edit field or clear the range selection."""
        if self._edit is not None:
            self._close_editor()
        elif self.range_anchor is not None:
            self.range_anchor = None
            self.refresh_view()

    def _close_editor(self) -> None:
        self._edit = None
        edit = self.query_one("#plan-edit", Input)
        edit.add_class("hidden")
        (self.fence_table if self.fence_mode else self.table).focus()

    def on_input_submitted(self, event: Input.Submitted) -> None:
        """Apply the edit field."""
        if event.input.id != "plan-edit" or self._edit is None:
            return
        event.stop()
        kind, row, field = self._edit
        self._close_editor()
        text = event.value.strip()
        if kind == "cell":
            try:
                self.editor.set_cell(row, field, text)
            except CellError as exc:
                self.rejected[(row, field)] = (text, exc.reason)
                self.refresh_view()
                return
            self.rejected.pop((row, field), None)
            self._after_edit(row)
        elif kind == "fence":
            self._set_fence_cell(row, field, text)
        elif kind == "alt":
            try:
                alt = float(text)
            except ValueError:
                self._error(f"altitude {text!r} is not a number")
                return
            self.change_altitude(row, int(field), alt)
        elif kind == "home":
            words = text.split()
            try:
                lat, lon, alt = (float(w) for w in words)
            except ValueError:
                self._error(f"planned home needs three numbers: lat_deg lon_deg alt_amsl_m, got {text!r}")
                return
            self.editor.set_home(planned_home(lat, lon, alt))
            self._after_edit()

    def discard_question(self) -> str:
        """What unsaved edits an action would throw away ("" when none)."""
        if not self.dirty or not (self.editor.items or self.path):
            return ""
        return f"the unsaved edits to {self.path.name if self.path else 'the plan'}"

    def action_open(self) -> None:
        """Pick a mission file to open (asking first when that would discard unsaved edits)."""
        unsaved = self.discard_question()
        if unsaved:
            self.app.push_screen(
                ConfirmDialog(f"Open another mission and discard {unsaved}", "ctrl+s saves them first."),
                lambda yes: self._pick_to_open() if yes else None)
        else:
            self._pick_to_open()

    def open_path_asking(self, path: Path, then: Callable[[], None] | None = None) -> None:
        """Open a file named on the command line (`wp load`), asking first, as ctrl+o does, when
        that would discard unsaved edits; ``then`` runs once it opened."""

        def go(yes: bool | None = True) -> None:
            if yes and self.open_path(path) and then is not None:
                then()

        unsaved = self.discard_question()
        if unsaved:
            self.app.push_screen(
                ConfirmDialog(f"Open {path.name} and discard {unsaved}", "ctrl+s saves them first."), go)
        else:
            go()

    def _pick_to_open(self) -> None:
        start = self.path.parent if self.path else self.start_dir
        self.app.push_screen(FilePicker("Open mission", start, MISSION_SUFFIXES), self._opened)

    def _opened(self, path: Path | None) -> None:
        if path is not None:
            self.open_path(path)

    def default_save_path(self) -> Path:
        """The save dialog's proposal: where this session last saved this plan, else a new file.

        Never an existing file the user did not save to: an opened file (a shipped example,
        another mission) is only overwritten by typing its name.
        """
        if self.saved_to is not None and self.saved_to == self.path:
            return self.saved_to
        folder = self.saved_to.parent if self.saved_to is not None else self.start_dir
        stem, suffix = (self.path.stem, self.path.suffix) if self.path else ("mission", ".plan")
        candidate, n = folder / f"{stem}{suffix}", 2
        while candidate.exists():
            candidate, n = folder / f"{stem}-{n}{suffix}", n + 1
        return candidate

    def action_save(self) -> None:
        """Pick a file name to save to (.plan or .waypoints)."""
        proposal = self.default_save_path()
        self.app.push_screen(FilePicker("Save mission as", proposal.parent, MISSION_SUFFIXES, proposal.name), self._saved)

    def _saved(self, path: Path | None) -> None:
        if path is None:
            return
        if path.exists() and path != self.saved_to:
            self.app.push_screen(ConfirmDialog(f"Overwrite {path}", "The file exists; Esc keeps it."),
                                 lambda yes: self.save_path(path) if yes else None)
        else:
            self.save_path(path)

    # ----- transfers ---------------------------------------------------------------

    def action_upload(self) -> None:
        """Send the mission to the vehicle (refused while the plan has problems)."""
        if self._refuse_if_invalid("uploaded"):
            return
        if not self.editor.items:
            self._error("not uploaded: the plan is empty (use wp clear to clear the vehicle)")
            return
        self._start_transfer("upload")
        self._uploading = self.editor.items
        self.app.session.upload_mission(
            self.editor.mission,
            lambda f: self.post_message(self.TransferProgress(f)),
            lambda outcome: self.post_message(self.TransferDone("upload", outcome)),
        )

    def action_download(self) -> None:
        """Read the vehicle's mission into the planner."""
        self._start_transfer("download")
        self.app.session.download_mission(
            lambda f: self.post_message(self.TransferProgress(f)),
            lambda outcome, mission: self.post_message(self.TransferDone("download", outcome, mission)),
        )

    def _start_transfer(self, what: str) -> None:
        self.transfer_busy = True
        self.query_one(ProgressBar).update(progress=0.0)
        self.query_one("#plan-result", Label).update(f"{what}ing...")

    def on_plan_pane_transfer_progress(self, event: TransferProgress) -> None:
        """Move the progress bar."""
        if math.isfinite(event.fraction):
            self.query_one(ProgressBar).update(progress=min(max(event.fraction, 0.0), 1.0))

    def on_plan_pane_transfer_done(self, event: TransferDone) -> None:
        """Show the vehicle's result; load a downloaded mission."""
        self.transfer_busy = False
        style = "bold green" if event.outcome.ok else "bold red"
        self.query_one("#plan-result", Label).update(Text(f"{event.what}: {event.outcome.text}", style))
        if event.outcome.ok:
            self.query_one(ProgressBar).update(progress=1.0)
            if event.what == "upload":
                self.vehicle_confirmed(self._uploading, "upload")
            elif event.mission is not None:
                home = self.editor.mission.planned_home
                keep_home = event.mission.planned_home is None and home is not None
                mission = replace(event.mission, planned_home=home) if keep_home else event.mission
                self.vehicle_items, self.vehicle_items_by = mission.items, "download"
                self.set_mission(mission, None, dirty=True)
        self.app.log_note(f"mission {event.what}: {event.outcome.text}", 6 if event.outcome.ok else 3)


def _holding(mission: Mission) -> str:
    """What a plan holds, for notes and questions ("a 6-item mission, a fence of 1 polygon(s), 2 rally point(s)")."""
    parts = [f"a {len(mission.items)}-item mission"] if mission.items else []
    fence = mission.fence
    if fence is not None and (fence.polygons or fence.circles):
        zones = [f"{len(fence.polygons)} polygon(s)"] * bool(fence.polygons) + [f"{len(fence.circles)} circle(s)"] * bool(fence.circles)
        parts.append("a fence of " + " and ".join(zones))
    if mission.rally is not None and mission.rally.points:
        parts.append(f"{len(mission.rally.points)} rally point(s)")
    return ", ".join(parts) or "nothing"
