"""The planner's fence table: one row per polygon vertex, fence circle and rally point.

Shown in place of the waypoint table while the plan screen is in fence mode (f).
The table never edits the plan itself: Enter on a cell posts `EditRequested` and the
plan screen decides, as `MissionTable` does.
"""

from __future__ import annotations

import math

from rich.text import Text
from textual.widgets import DataTable

from groundnav.ui.fence_edit import FenceRef, FenceRow
from groundnav.ui.widgets.edit_field import KeysInOrder
from groundnav.ui.widgets.mission_table import MissionTable

#: (field, header) of the columns after the row name.
COLUMNS: tuple[tuple[str, str], ...] = (("zone", "zone"), ("lat", "lat deg"), ("lon", "lon deg"), ("size", "radius / alt m"))
_ZONE_TEXT = {True: ("keep in", "green"), False: ("keep out", "red")}


def zone_text(row: FenceRow) -> Text:
    """What the zone column shows: keep in (green), keep out (red), rally (yellow)."""
    if row.ref.kind == "rally":
        return Text("rally", "yellow")
    label, colour = _ZONE_TEXT[row.inclusion]
    return Text(f"{label} {row.ref.kind}", colour)


class FenceTable(KeysInOrder, DataTable):
    """The plan's geofence and rally points, row by row (`groundnav.ui.fence_edit.rows`)."""

    DEFAULT_CSS = """
    FenceTable { height: 1fr; }
    """

    class EditRequested(MissionTable.EditRequested):
        """Enter was pressed on a cell: edit `field` of row `row` (handled as `on_fence_table_edit_requested`)."""

    def __init__(self, **kwargs) -> None:
        super().__init__(cursor_type="cell", zebra_stripes=True, **kwargs)
        self.fence_rows: list[FenceRow] = []

    def on_mount(self) -> None:
        """Create the columns."""
        self.add_column("row", key="ref")
        for field, header in COLUMNS:
            self.add_column(header, key=field)

    def show(self, fence_rows: list[FenceRow]) -> None:
        """Redraw every row, keeping the cursor where it was (clamped)."""
        self.fence_rows = fence_rows
        cursor = self.cursor_coordinate
        self.clear()
        for row in fence_rows:
            size = "" if math.isnan(row.size) else f"{row.size:g}"
            self.add_row(Text(row.ref.text, "bold"), zone_text(row), f"{row.lat_deg:.7f}", f"{row.lon_deg:.7f}", size,
                         key=row.ref.text)  # fmt: skip
        if fence_rows:
            self.move_cursor(row=min(cursor.row, len(fence_rows) - 1), column=max(cursor.column, 1))

    @property
    def cursor_ref(self) -> FenceRef | None:
        """The row under the cursor (None when the table is empty)."""
        row = self.cursor_coordinate.row
        return self.fence_rows[row].ref if 0 <= row < len(self.fence_rows) else None

    @property
    def cursor_field(self) -> str:
        """The field under the cursor (the row-name column counts as "zone")."""
        return COLUMNS[max(self.cursor_coordinate.column, 1) - 1][0]

    def select_ref(self, ref: FenceRef) -> None:
        """Put the cursor on ``ref``'s row (when it exists)."""
        for i, row in enumerate(self.fence_rows):
            if row.ref == ref:
                self.move_cursor(row=i)
                return

    def action_select_cursor(self) -> None:
        """Enter: ask to edit the cell under the cursor."""
        if self.row_count:
            self.post_message(self.EditRequested(self.cursor_coordinate.row, self.cursor_field))
