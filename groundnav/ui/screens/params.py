"""The parameters screen: list with search, checked edits with echo confirmation, file load with diff, save.

Each row shows what the vehicle's parameter metadata says (range, units, description,
the meaning of an enum's value); the highlighted parameter's long description,
default and enum values are shown under the table. A value outside the range is
refused here, naming the range, before anything is sent.
"""

from __future__ import annotations

import math
from pathlib import Path

from rich.text import Text
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Vertical
from textual.message import Message
from textual.widgets import DataTable, Input, Label

from groundnav.formats.params import ParamFileError, read_params, write_params
from groundnav.ui.screens.param_diff import ParamChange, ParamDiffScreen
from groundnav.ui.session import Outcome
from groundnav.ui.views import ParamView
from groundnav.ui.widgets.edit_field import EditField, KeysInOrder
from groundnav.ui.widgets.file_picker import FilePicker

PARAM_SUFFIXES = (".params", ".param", ".parm", ".txt")
INT32_MIN, INT32_MAX = -(2**31), 2**31 - 1
#: Relative tolerance when comparing file and vehicle values (float32 on the wire).
FLOAT_REL_TOL = 1e-6


def check_value(param: ParamView, value: float) -> str:
    """Why a value cannot be sent to a parameter, or "" when it can."""
    if not math.isfinite(value):
        return f"{param.name}: value must be finite"
    if param.is_int and (value != int(value) or not INT32_MIN <= value <= INT32_MAX):
        return f"{param.name} is an integer parameter: {value:g} is not a 32-bit integer"
    below = math.isfinite(param.min_value) and value < param.min_value
    if below or (math.isfinite(param.max_value) and value > param.max_value):
        units = f" {param.units}" if param.units else ""
        return f"{param.name}: {value:g} is outside its range [{param.min_value:g}, {param.max_value:g}]{units}"
    return ""


def same_value(a: float, b: float) -> bool:
    """True when two parameter values are equal to float32 precision."""
    return math.isclose(a, b, rel_tol=FLOAT_REL_TOL, abs_tol=1e-9)


def _fmt(p: ParamView) -> str:
    if p.is_int:
        return str(int(p.value))
    return f"{p.value:.{p.decimals}f}" if p.decimals is not None else f"{p.value:.6g}"


def _meaning(p: ParamView) -> str:
    """The enum name of the value ("" when not an enum or not a listed value)."""
    return dict(p.values).get(int(p.value), "") if p.values and p.value == int(p.value) else ""


def _range(p: ParamView) -> str:
    if not (math.isfinite(p.min_value) or math.isfinite(p.max_value)):
        return ""
    return f"{p.min_value:g}..{p.max_value:g}"


def describe(p: ParamView) -> str:
    """The detail line of one parameter: description, long description, default, enum values."""
    parts = [f"{p.name}: {p.description or 'no description from the vehicle'}"]
    if p.long_description:
        parts.append(p.long_description)
    if math.isfinite(p.default):
        parts.append(f"default {int(p.default) if p.is_int else f'{p.default:g}'}{' ' + p.units if p.units else ''}")
    if p.values:
        parts.append("values: " + ", ".join(f"{v} {name}" for v, name in p.values))
    return "  |  ".join(parts)


class ParamsTable(KeysInOrder, DataTable):
    """The parameter list; keys typed right after `e` reach the edit field it opens."""


class ParamsPane(Vertical):
    """Vehicle parameters."""

    BINDINGS = [
        Binding("slash", "search", "Search"),
        Binding("e", "edit", "Edit"),
        Binding("f", "fetch", "Fetch all"),
        Binding("ctrl+o", "load", "Load file"),
        Binding("ctrl+s", "save", "Save file"),
        Binding("escape", "cancel", "Cancel", show=False),
    ]

    class SetDone(Message):
        """A parameter set finished with the vehicle's echo (posted from the link thread)."""

        def __init__(self, name: str, value: float, outcome: Outcome) -> None:
            super().__init__()
            self.name = name
            self.value = value
            self.outcome = outcome

    def __init__(self, start_dir: Path | None = None, **kwargs) -> None:
        super().__init__(**kwargs)
        self.params: dict[str, ParamView] = {}
        self.expected = 0
        self.pattern = ""
        self.start_dir = start_dir or Path.cwd()
        self._editing: str | None = None
        self._shown: tuple[tuple[ParamView, ...], str] | None = None
        self.pending: dict[str, float] = {}
        self._count_text = ""
        self._message = "no parameters yet: press f to fetch"
        self._message_is_error = False

    def compose(self) -> ComposeResult:
        """Search field, table, edit field, status."""
        yield EditField(placeholder="/ search parameters (substring)", id="params-search")
        yield ParamsTable(cursor_type="row", zebra_stripes=True, id="params-table")
        yield Label("", id="params-detail")
        yield EditField(id="params-edit", classes="hidden", select_on_focus=False)
        yield Label(self._message, id="params-status")

    def on_mount(self) -> None:
        """Create the columns."""
        table = self._table = self.query_one("#params-table", DataTable)
        table.add_column("name", key="name")
        table.add_column("value", key="value")
        table.add_column("type", key="type")
        table.add_column("range", key="range")
        table.add_column("units", key="units")
        table.add_column("description", key="description")

    def show(self, params: tuple[ParamView, ...], expected: int) -> None:
        """Take the poll's parameters; redraw only when they or the filter changed."""
        if self._shown == (params, self.pattern):
            return
        self._shown = (params, self.pattern)
        self.params = {p.name: p for p in params}
        self.expected = expected
        table = self._table
        row = table.cursor_coordinate.row
        table.clear()
        pattern = self.pattern.upper()
        for p in params:
            if pattern and pattern not in p.name:
                continue
            style = "bold yellow" if p.name in self.pending else ""
            meaning = _meaning(p)
            value = Text(_fmt(p) + (f" ({meaning})" if meaning else ""), style)
            table.add_row(Text(p.name, style), value, "int" if p.is_int else "float", _range(p), p.units,
                          p.description, key=p.name)  # fmt: skip
        if table.row_count:
            table.move_cursor(row=min(row, table.row_count - 1))
            self._show_detail()
        if params:
            if self._message.startswith("no parameters yet"):
                self._message = ""
            self._count_text = f"{len(params)}/{expected or len(params)} parameters"
            self._status(self._message, self._message_is_error, announce=False)

    def _show_detail(self) -> None:
        name = self._selected_name()
        param = self.params.get(name) if name else None
        self.query_one("#params-detail", Label).update(Text(describe(param), "dim") if param else "")

    def on_data_table_row_highlighted(self, event: DataTable.RowHighlighted) -> None:
        """Show the highlighted parameter's details."""
        if event.data_table.id == "params-table":
            self._show_detail()

    def search(self, pattern: str) -> None:
        """Filter the list to names containing `pattern` (case-insensitive)."""
        self.pattern = pattern
        self.query_one("#params-search", Input).value = pattern
        self.show(tuple(self.params.values()), self.expected)

    def on_input_changed(self, event: Input.Changed) -> None:
        """Filter as the user types in the search field."""
        if event.input.id == "params-search":
            self.search(event.value)

    def action_search(self) -> None:
        """Focus the search field."""
        self.query_one("#params-search", Input).focus()

    def action_fetch(self) -> None:
        """Download every parameter."""
        self.app.run_command_line("param fetch")

    def _selected_name(self) -> str | None:
        table = self.query_one("#params-table", DataTable)
        if not table.row_count:
            return None
        return table.coordinate_to_cell_key(table.cursor_coordinate).row_key.value

    def action_edit(self) -> None:
        """Edit the selected parameter's value."""
        name = self._selected_name()
        if name is None:
            return
        self._editing = name
        edit = self.query_one("#params-edit", Input)
        edit.border_title = f"{name} (Enter to send, Esc to cancel)"
        edit.open(_fmt(self.params[name]))

    def on_data_table_row_selected(self, event: DataTable.RowSelected) -> None:
        """Enter on a row edits it."""
        if event.data_table.id == "params-table":
            self.action_edit()

    def action_cancel(self) -> None:
        """Close the edit field."""
        self._editing = None
        self.query_one("#params-edit", Input).add_class("hidden")
        self.query_one("#params-table", DataTable).focus()

    def on_input_submitted(self, event: Input.Submitted) -> None:
        """Send an edited value (search Enter just moves to the table)."""
        if event.input.id == "params-search":
            event.stop()
            self.query_one("#params-table", DataTable).focus()
            return
        if event.input.id != "params-edit" or self._editing is None:
            return
        event.stop()
        name = self._editing
        self.action_cancel()
        try:
            value = float(event.value)
        except ValueError:
            self._status(f"{name}: {event.value!r} is not a number", error=True)
            return
        self.request_set(name, value)

    def request_set(self, name: str, value: float) -> bool:
        """Check a value and send it; the result arrives as `SetDone`. Returns False when refused here."""
        param = self.params.get(name)
        if param is None:
            self._status(f"unknown parameter {name} (fetch the list first)", error=True)
            return False
        problem = check_value(param, value)
        if problem:
            self._status(problem, error=True)
            return False
        self.pending[name] = value
        self._shown = None
        self._status(f"{name} <- {value:g}: waiting for the vehicle's echo")
        self.app.session.set_param(name, value, lambda outcome: self.post_message(self.SetDone(name, value, outcome)))
        return True

    def on_params_pane_set_done(self, event: SetDone) -> None:
        """Report the echo: confirmed, refused or timed out."""
        self.pending.pop(event.name, None)
        self._shown = None
        self._status(f"{event.name}: {event.outcome.text}", error=not event.outcome.ok)
        self.app.log_note(f"param set {event.name} {event.value:g}: {event.outcome.text}", 6 if event.outcome.ok else 3)

    def _status(self, text: str, error: bool = False, announce: bool = True) -> None:
        self._message, self._message_is_error = text, error
        out = Text(self._count_text, "dim")
        if text:
            out.append("  |  " if self._count_text else "")
            out.append(text, "bold red" if error else "")
        self.query_one("#params-status", Label).update(out)
        if error and announce:
            self.app.notify(text, severity="error")

    def load_path(self, path: Path) -> bool:
        """Read a parameter file and open the difference review; nothing is sent before it."""
        try:
            entries = read_params(path)
        except (OSError, ParamFileError) as exc:
            self._status(f"cannot load {path}: {exc}", error=True)
            return False
        changes = []
        for entry in entries:
            current = self.params.get(entry.name)
            if current is None:
                changes.append(ParamChange(entry.name, math.nan, entry.value, "not on vehicle"))
            elif not same_value(current.value, entry.value):
                changes.append(ParamChange(entry.name, current.value, entry.value, check_value(current, entry.value)))
        if not changes:
            self._status(f"{path}: every value already matches the vehicle")
            return True
        self.app.push_screen(ParamDiffScreen(str(path), changes), self._send_selected)
        return True

    def _send_selected(self, selected: list[ParamChange] | None) -> None:
        for change in selected or []:
            self.request_set(change.name, change.file_value)

    def save_path(self, path: Path) -> bool:
        """Write the vehicle's parameters as a QGC `.params` file."""
        if not self.params:
            self._status("no parameters to save (fetch them first)", error=True)
            return False
        try:
            write_params(path, [(p.name, p.value, p.is_int) for p in self.params.values()])
        except OSError as exc:
            self._status(f"cannot save {path}: {exc}", error=True)
            return False
        self._status(f"saved {len(self.params)} parameters to {path}")
        return True

    def action_load(self) -> None:
        """Pick a parameter file to compare and send."""
        self.app.push_screen(FilePicker("Load parameters", self.start_dir, PARAM_SUFFIXES), lambda p: p and self.load_path(p))

    def action_save(self) -> None:
        """Pick a file to save the parameters to."""
        self.app.push_screen(FilePicker("Save parameters", self.start_dir, PARAM_SUFFIXES, "vehicle.params"), lambda p: p and self.save_path(p))
