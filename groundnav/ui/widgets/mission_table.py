"""The planner's waypoint table: a view of a mission with problems marked on their cells.

Columns are labelled for the item under the cursor, as QGC labels a command's fields
("accept m (p2)" on a waypoint, "speed m/s (p2)" on a DO_CHANGE_SPEED); a field the
command does not use is blank instead of a misleading 0.0.
"""

from __future__ import annotations

from rich.text import Text
from textual.message import Message
from textual.widgets import DataTable

from groundnav.model.mission import MissionItem, MissionValidationError
from groundnav.ui.mission_edit import COLUMNS, cell_text, column_label
from groundnav.ui.widgets.edit_field import KeysInOrder

#: Style of a cell holding an invalid value or rejected text.
ERROR_STYLE = "bold white on red"
RANGE_STYLE = "on grey30"


class MissionTable(KeysInOrder, DataTable):
    """One row per mission item, one column per editable field.

    The table never edits the mission itself: Enter on a cell posts `EditRequested`
    and the plan screen decides.
    """

    DEFAULT_CSS = """
    MissionTable { height: 1fr; }
    """

    class EditRequested(Message):
        """Enter was pressed on a cell: edit `field` of item `row`."""

        def __init__(self, row: int, field: str) -> None:
            super().__init__()
            self.row = row
            self.field = field

    def __init__(self, **kwargs) -> None:
        super().__init__(cursor_type="cell", zebra_stripes=True, **kwargs)
        #: The command the column headers are labelled for (None: the generic labels).
        self.header_command: int | None = None

    def on_mount(self) -> None:
        """Create the columns."""
        self._add_columns(None)

    def _add_columns(self, command: int | None) -> None:
        self.header_command = command
        self.add_column("#", key="seq")
        for column in COLUMNS:
            self.add_column(column_label(command, column.field), key=column.field)

    def show(
        self,
        items: tuple[MissionItem, ...],
        problems: list[MissionValidationError],
        rejected: dict[tuple[int, str], str],
        selected: tuple[int, int] | None,
        vehicle_item: int = -1,
    ) -> None:
        """Redraw every row.

        Args:
            items: The mission's items.
            problems: Validation problems; their cells are marked.
            rejected: (row, field) -> text the user typed that was not a value; shown in place.
            selected: Inclusive row range selected for a range edit, or None.
            vehicle_item: The item the vehicle is flying to (marked with >), -1 for none.
        """
        bad = {(p.item_index, p.field) for p in problems if p.item_index is not None}
        cursor = self.cursor_coordinate
        command = items[min(cursor.row, len(items) - 1)].command if items else None
        if command != self.header_command:
            self.clear(columns=True)
            self._add_columns(command)
        else:
            self.clear()
        for i, item in enumerate(items):
            in_range = selected is not None and selected[0] <= i <= selected[1]
            marker = ">" if i == vehicle_item else ""
            cells = [Text(f"{marker}{i}", "bold magenta" if marker else (RANGE_STYLE if in_range else ""))]
            for column in COLUMNS:
                if (i, column.field) in rejected:
                    cells.append(Text(rejected[(i, column.field)], ERROR_STYLE))
                    continue
                style = ERROR_STYLE if (i, column.field) in bad else (RANGE_STYLE if in_range else "")
                cells.append(Text(cell_text(item, column.field), style))
            self.add_row(*cells, key=str(i))
        if items:
            self.cursor_coordinate = cursor
            self.move_cursor(row=min(cursor.row, len(items) - 1), column=max(cursor.column, 1))

    @property
    def cursor_field(self) -> str:
        """The `MissionItem` field under the cursor (the # column counts as "command")."""
        col = self.cursor_coordinate.column
        return COLUMNS[max(col, 1) - 1].field

    def action_select_cursor(self) -> None:
        """Enter: ask to edit the cell under the cursor."""
        if self.row_count:
            self.post_message(self.EditRequested(self.cursor_coordinate.row, self.cursor_field))
