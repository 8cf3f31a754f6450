"""The plan screen driven by keys through Textual's Pilot."""

from pathlib import Path

import pytest

from textual.widgets import DirectoryTree

from groundnav.formats.mission_file import load_mission
from groundnav.model.mission import Mission, planned_home
from groundnav.ui.app import GroundnavApp
from groundnav.ui.fence_edit import FenceRef
from groundnav.ui.session import Outcome
from groundnav.ui.widgets.mission_table import ERROR_STYLE
from groundnav.ui.widgets.status_line import format_flight_time
from groundnav.ui.screens.plan import PlanPane

from tests.groundnav.ui.fakes import ScriptedSession

HOME = planned_home(47.3977419, 8.5455938, 488.0)
SIZE = (140, 40)


async def enter_text(pilot, app, text: str) -> None:
    """Type into the open edit field (set at once: each simulated key costs an idle wait) and press Enter."""
    app.query_one("#plan-edit").value = text
    await pilot.press("enter")


def planner_app(**kwargs) -> GroundnavApp:
    return GroundnavApp(mission=Mission(planned_home=HOME), start_screen="plan", **kwargs)


async def test_mission_is_edited_by_keys_add_move_delete_undo():
    app = planner_app()
    async with app.run_test(size=SIZE) as pilot:
        plan = app.query_one(PlanPane)
        await pilot.press("a", "a", "a")
        assert len(plan.editor.items) == 3
        first, second = plan.editor.items[0], plan.editor.items[1]
        await pilot.press("up", "shift+up")  # cursor on row 1, move it to row 0
        assert plan.editor.items[0] == second and plan.editor.items[1] == first
        await pilot.press("x")
        assert len(plan.editor.items) == 2
        await pilot.press("u", "u")
        assert plan.editor.items[:2] == (first, second)
        assert len(plan.editor.items) == 3
        assert plan.table.row_count == 3


async def test_edit_cell_by_keys_sets_the_value():
    app = planner_app()
    async with app.run_test(size=SIZE) as pilot:
        plan = app.query_one(PlanPane)
        await pilot.press("a", "right", "right", "right")  # to the alt column
        assert plan.table.cursor_field == "alt_m"
        await pilot.press("enter")
        await enter_text(pilot, app, "22.5")
        assert plan.editor.items[0].alt_m == 22.5


async def test_bad_cell_value_shows_an_inline_error_on_that_cell():
    app = planner_app()
    async with app.run_test(size=SIZE) as pilot:
        plan = app.query_one(PlanPane)
        await pilot.press("a", "right", "right", "right", "e")
        await enter_text(pilot, app, "abc")
        assert (0, "alt_m") in plan.rejected
        cell = plan.table.get_cell_at((0, 4))
        assert cell.plain == "abc" and str(cell.style) == ERROR_STYLE
        assert "is not a number" in str(app.query_one("#plan-error").render())
        # an out-of-range latitude parses, is kept and is marked until fixed
        await pilot.press("left", "left", "e")
        await enter_text(pilot, app, "95")
        assert str(plan.table.get_cell_at((0, 2)).style) == ERROR_STYLE
        assert "latitude 95" in str(app.query_one("#plan-error").render())


async def test_saved_mission_reloads_identically(tmp_path: Path):
    app = planner_app()
    async with app.run_test(size=SIZE) as pilot:
        plan = app.query_one(PlanPane)
        await pilot.press("a", "a", "a", "a")
        for suffix in (".plan", ".waypoints"):
            path = tmp_path / f"loop{suffix}"
            app.run_command_line(f"wp save {path}")
            await pilot.pause()
            assert load_mission(path) == plan.editor.mission or load_mission(path).items == plan.editor.items
            saved = plan.editor.items
            await pilot.press("x", "x")
            app.run_command_line(f"wp load {path}")
            await pilot.pause()
            await pilot.press("y")  # discard the two deletions (wp load asks, as ctrl+o does)
            await pilot.pause()
            assert plan.editor.items == saved
            assert plan.editor.mission.planned_home == HOME


async def test_save_and_open_through_the_file_picker(tmp_path: Path):
    app = planner_app()
    async with app.run_test(size=SIZE) as pilot:
        plan = app.query_one(PlanPane)
        plan.start_dir = tmp_path
        await pilot.press("a", "a", "ctrl+s")
        await pilot.pause()
        field = app.screen.query_one("#picker-path")
        field.value = str(tmp_path / "picked.waypoints")
        await pilot.press("enter")
        await pilot.pause()
        assert (tmp_path / "picked.waypoints").exists()
        await pilot.press("x", "x", "ctrl+o", "y")  # y: discard the unsaved deletions
        await pilot.pause()
        field = app.screen.query_one("#picker-path")
        field.value = str(tmp_path / "picked.waypoints")
        field.focus()
        await pilot.press("enter")
        await pilot.pause()
        assert len(plan.editor.items) == 2


async def test_unreadable_file_reports_the_error_and_keeps_the_plan(tmp_path: Path):
    bad = tmp_path / "bad.waypoints"
    bad.write_text("QGC WPL 110\n0\t1\t0\t16\n")
    app = planner_app()
    async with app.run_test(size=SIZE) as pilot:
        plan = app.query_one(PlanPane)
        await pilot.press("a")
        app.run_command_line(f"wp load {bad}")
        await pilot.pause()
        await pilot.press("y")
        await pilot.pause()
        assert len(plan.editor.items) == 1
        error = str(app.query_one("#plan-error").render())
        assert error.count(str(bad)) == 1 and f"{bad}:2:" in error  # the file and line, said once


async def test_crafted_plan_is_an_error_line_not_an_exit(tmp_path: Path):
    deep = tmp_path / "deep.plan"
    deep.write_text("[" * 100_000 + "]" * 100_000)  # RecursionError ended the TUI (issue 21)
    app = planner_app()
    async with app.run_test(size=SIZE) as pilot:
        plan = app.query_one(PlanPane)
        await pilot.press("a")
        app.run_command_line(f"wp load {deep}")
        await pilot.pause()
        await pilot.press("y")  # discard the unsaved item
        await pilot.pause()
        assert app.is_running and len(plan.editor.items) == 1
        assert "nested deeper than 64 levels" in str(app.query_one("#plan-error").render())


async def test_range_altitude_by_keys():
    app = planner_app()
    async with app.run_test(size=SIZE) as pilot:
        plan = app.query_one(PlanPane)
        await pilot.press("a", "a", "a", "a", "up", "up", "v", "down")  # rows 2..3... anchor at 1
        assert plan.selected_range() == (1, 2)
        await pilot.press("c")
        await enter_text(pilot, app, "30")
        assert [it.alt_m for it in plan.editor.items] == [10.0, 30.0, 30.0, 10.0]


async def test_upload_shows_progress_and_the_vehicle_result():
    session = ScriptedSession()
    app = planner_app(session=session)
    async with app.run_test(size=SIZE) as pilot:
        plan = app.query_one(PlanPane)
        await pilot.press("a", "a", "ctrl+w")
        await pilot.pause()
        assert len(session.uploads) == 1 and session.uploads[0].items == plan.editor.items
        assert app.query_one("#plan-progress").progress == 1.0
        assert "upload: ACCEPTED" in str(app.query_one("#plan-result").render())


async def test_invalid_plan_is_not_uploaded():
    session = ScriptedSession()
    app = planner_app(session=session)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("a", "right", "e")
        await enter_text(pilot, app, "-91")
        await pilot.press("ctrl+w")
        await pilot.pause()
        assert session.uploads == []
        assert "not uploaded" in str(app.query_one("#plan-error").render())


async def test_planning_works_offline_and_upload_says_why_not():
    app = planner_app()
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("a", "ctrl+w")
        await pilot.pause()
        assert "no vehicle connected" in str(app.query_one("#plan-result").render())


async def test_download_replaces_the_plan_and_keeps_the_planned_home():
    from groundnav.model.mission import waypoint

    session = ScriptedSession()
    session.download_result = Mission(items=(waypoint(47.398, 8.546, 12.0), waypoint(47.399, 8.546, 12.0)))
    app = planner_app(session=session)
    async with app.run_test(size=SIZE) as pilot:
        plan = app.query_one(PlanPane)
        await pilot.press("a", "ctrl+r")
        await pilot.pause()
        assert plan.editor.items == session.download_result.items
        assert plan.editor.mission.planned_home == HOME
        assert "download: ACCEPTED" in str(app.query_one("#plan-result").render())
        await pilot.press("u")  # a download is undoable like any edit
        assert len(plan.editor.items) == 1


def summary(app) -> str:
    return str(app.query_one("#plan-summary").render())


async def test_not_uploaded_marker_clears_after_a_successful_upload_and_returns_on_edit():
    session = ScriptedSession()
    app = planner_app(session=session)
    async with app.run_test(size=SIZE) as pilot:
        plan = app.query_one(PlanPane)
        await pilot.press("a", "a")
        assert "● not uploaded" in summary(app)
        app.poll()
        assert "● not uploaded" in app.status_line.render().plain
        await pilot.press("ctrl+w")
        await pilot.pause()
        assert plan.upload_note == ""
        assert "✓ on vehicle" in summary(app) and "not uploaded" not in summary(app)
        app.poll()
        assert "●" not in app.status_line.render().plain
        await pilot.press("a")
        assert "● modified since upload" in summary(app)
        await pilot.press("u")  # back to what the vehicle holds
        assert "✓ on vehicle" in summary(app)


async def test_failed_upload_keeps_the_marker_because_the_old_mission_stays_on_the_vehicle():
    session = ScriptedSession()
    app = planner_app(session=session)
    async with app.run_test(size=SIZE) as pilot:
        plan = app.query_one(PlanPane)
        await pilot.press("a", "ctrl+w")
        await pilot.pause()
        await pilot.press("a")
        session.outcome = Outcome(False, "upload: MAV_MISSION_NO_SPACE")
        await pilot.press("ctrl+w")
        await pilot.pause()
        assert len(session.uploads) == 2
        assert "MAV_MISSION_NO_SPACE" in str(app.query_one("#plan-result").render())
        assert plan.upload_note == "modified since upload"
        assert len(plan.vehicle_items) == 1  # still the first upload


async def test_loaded_file_is_not_uploaded_until_sent(tmp_path: Path):
    session = ScriptedSession()
    app = planner_app(session=session)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("a", "ctrl+w")
        await pilot.pause()
        path = tmp_path / "other.plan"
        app.run_command_line(f"wp save {path}")
        app.run_command_line(f"wp load {path}")  # the same items: still what the vehicle holds
        await pilot.pause()
        assert "✓ on vehicle" in summary(app)
        await pilot.press("a")
        app.run_command_line(f"wp save {path}")
        await pilot.press("x")
        app.run_command_line(f"wp load {path}")
        await pilot.pause()
        await pilot.press("y")  # discard the deletion
        await pilot.pause()
        assert "● modified since upload" in summary(app)


async def test_download_clears_the_marker_and_wp_clear_sets_it():
    from groundnav.model.mission import waypoint

    session = ScriptedSession()
    session.download_result = Mission(items=(waypoint(47.398, 8.546, 12.0),))
    app = planner_app(session=session)
    async with app.run_test(size=SIZE) as pilot:
        plan = app.query_one(PlanPane)
        await pilot.press("a", "a")
        assert plan.upload_note == "not uploaded"
        await pilot.press("ctrl+r")
        await pilot.pause()
        assert plan.upload_note == ""
        app.run_command_line("wp clear")
        await pilot.pause()
        assert plan.upload_note == "not uploaded (vehicle mission cleared)"
        assert "● not uploaded (vehicle mission cleared)" in summary(app)


async def test_failed_download_keeps_the_marker():
    session = ScriptedSession()
    session.outcome = Outcome(False, "download: timed out")
    app = planner_app(session=session)
    async with app.run_test(size=SIZE) as pilot:
        plan = app.query_one(PlanPane)
        await pilot.press("a", "ctrl+r")
        await pilot.pause()
        assert plan.upload_note == "not uploaded"
        assert len(plan.editor.items) == 1


async def test_empty_plan_with_nothing_known_shows_no_marker():
    app = planner_app()
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        assert app.query_one(PlanPane).upload_note == ""
        assert "●" not in summary(app) and "✓" not in summary(app)


def write_plan(path: Path, n_items: int) -> Path:
    """A .plan with `n_items` waypoints, saved through the formats layer."""
    from groundnav.formats.mission_file import save_mission
    from groundnav.model.mission import waypoint

    save_mission(Mission(items=tuple(waypoint(47.398 + i * 1e-4, 8.546, 10.0) for i in range(n_items)), planned_home=HOME), path)
    return path


async def test_ctrl_o_asks_before_discarding_unsaved_edits(tmp_path: Path):
    from groundnav.ui.widgets.confirm import ConfirmDialog
    from groundnav.ui.widgets.file_picker import FilePicker

    app = planner_app()
    async with app.run_test(size=SIZE) as pilot:
        plan = app.query_one(PlanPane)
        plan.start_dir = tmp_path
        await pilot.press("a", "ctrl+o")
        await pilot.pause()
        assert isinstance(app.screen, ConfirmDialog) and "unsaved edits" in app.screen.question
        await pilot.press("n")
        await pilot.pause()
        assert not isinstance(app.screen, (ConfirmDialog, FilePicker)) and len(plan.editor.items) == 1
        await pilot.press("ctrl+o", "y")
        await pilot.pause()
        assert isinstance(app.screen, FilePicker)


async def test_ctrl_q_asks_before_discarding_unsaved_edits():
    from groundnav.ui.widgets.confirm import ConfirmDialog

    app = planner_app()
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("a", "ctrl+q")
        await pilot.pause()
        assert isinstance(app.screen, ConfirmDialog) and "unsaved edits" in app.screen.detail
        await pilot.press("n")
        assert app.is_running


async def test_undo_after_opening_a_file_brings_back_the_previous_file_and_its_name(tmp_path: Path):
    loop, hover = write_plan(tmp_path / "loop.plan", 4), write_plan(tmp_path / "hover.plan", 2)
    app = planner_app()
    async with app.run_test(size=SIZE) as pilot:
        plan = app.query_one(PlanPane)
        app.run_command_line(f"wp load {loop}")
        await pilot.press("a")  # an unsaved edit to loop.plan
        app.run_command_line(f"wp load {hover}")
        await pilot.pause()
        await pilot.press("y")  # discard it
        await pilot.pause()
        assert plan.path == hover and len(plan.editor.items) == 2 and not plan.dirty
        await pilot.press("u")
        assert plan.path == loop and len(plan.editor.items) == 5
        assert "loop.plan*" in summary(app) and "hover.plan" not in summary(app)
        await pilot.press("u")
        assert plan.path == loop and len(plan.editor.items) == 4 and not plan.dirty


async def test_the_save_dialog_never_proposes_an_opened_file(tmp_path: Path):
    shipped = write_plan(tmp_path / "loop.plan", 4)
    work = tmp_path / "work"
    work.mkdir()
    app = planner_app()
    async with app.run_test(size=SIZE) as pilot:
        plan = app.query_one(PlanPane)
        plan.start_dir = work
        app.run_command_line(f"wp load {shipped}")
        await pilot.press("a", "ctrl+s")
        await pilot.pause()
        assert app.screen.query_one("#picker-path").value == str(work / "loop.plan")
        await pilot.press("enter")
        await pilot.pause()
        assert len(load_mission(work / "loop.plan").items) == 5 and len(load_mission(shipped).items) == 4
        await pilot.press("a", "ctrl+s")  # now the plan is the one saved: ctrl+s saves there again
        await pilot.pause()
        assert app.screen.query_one("#picker-path").value == str(work / "loop.plan")
        await pilot.press("enter")
        await pilot.pause()
        assert len(load_mission(work / "loop.plan").items) == 6


async def test_saving_over_another_existing_file_asks_first(tmp_path: Path):
    from groundnav.ui.widgets.confirm import ConfirmDialog

    other = write_plan(tmp_path / "other.plan", 3)
    app = planner_app()
    async with app.run_test(size=SIZE) as pilot:
        plan = app.query_one(PlanPane)
        plan.start_dir = tmp_path
        await pilot.press("a", "ctrl+s")
        await pilot.pause()
        app.screen.query_one("#picker-path").value = str(other)
        await pilot.press("enter")
        await pilot.pause()
        assert isinstance(app.screen, ConfirmDialog) and "Overwrite" in app.screen.question
        await pilot.press("n")
        await pilot.pause()
        assert len(load_mission(other).items) == 3


async def test_a_path_typed_while_the_tree_has_focus_is_the_one_opened(tmp_path: Path):
    from tests.groundnav.ui.test_params_screen import send_burst

    write_plan(tmp_path / "aaa.plan", 4)  # the tree highlights this one first
    write_plan(tmp_path / "typed.plan", 2)
    app = planner_app()
    async with app.run_test(size=SIZE) as pilot:
        plan = app.query_one(PlanPane)
        plan.start_dir = tmp_path
        await pilot.press("ctrl+o")
        assert await until(pilot, lambda: isinstance(app.focused, DirectoryTree))  # the picker's tree has focus
        await send_burst(pilot, app, *"typed.plan", "enter")
        assert await until(pilot, lambda: plan.path is not None)
        assert plan.path == tmp_path / "typed.plan" and len(plan.editor.items) == 2


async def until(pilot, condition, timeout_s: float = 10.0) -> bool:
    """Let the app run until ``condition()`` holds (a loaded machine lags screens and layouts)."""
    import time

    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            return False
        await pilot.pause(0.05)
    return True


async def test_invalid_values_are_never_saved_or_uploaded(tmp_path: Path):
    session = ScriptedSession()
    app = planner_app(session=session)
    async with app.run_test(size=(80, 24)) as pilot:
        plan = app.query_one(PlanPane)
        await pilot.press("a", "right", "right", "right", "e")
        await enter_text(pilot, app, "abc")  # refused: the item still holds 10.0, which must not be saved in its place
        for attempt in ("wp save {}", "wp upload"):
            app.run_command_line(attempt.format(tmp_path / "mine.plan"))
            await pilot.pause()
            assert "is not a number" in str(app.query_one("#plan-error").render())
        assert not (tmp_path / "mine.plan").exists() and session.uploads == []
        await pilot.press("e")
        await enter_text(pilot, app, "12")
        await pilot.press("right", "e")  # acceptance radius
        await enter_text(pilot, app, "-2")
        app.run_command_line(f"wp save {tmp_path / 'mine.plan'}")
        await pilot.pause()
        assert "not saved" in str(app.query_one("#plan-error").render()) and "acceptance radius -2" in str(app.query_one("#plan-error").render())
        assert not (tmp_path / "mine.plan").exists()
        await pilot.press("e")
        await enter_text(pilot, app, "2")
        app.run_command_line(f"wp save {tmp_path / 'mine.plan'}")
        await pilot.pause()
        assert [(it.alt_m, it.param2) for it in load_mission(tmp_path / "mine.plan").items] == [(12.0, 2.0)]
        assert not plan.dirty


def header(app, field: str) -> str:
    return str(app.query_one(PlanPane).table.columns[field].label)


async def test_columns_are_labelled_for_the_command_under_the_cursor_and_fit_120_columns():
    from groundnav.formats.mission_file import load_mission

    loop = load_mission(Path(__file__).parents[3] / "missions" / "loop.waypoints")  # takeoff, CHANGE_SPEED 2 m/s, 4 corners
    app = GroundnavApp(mission=loop, start_screen="plan")
    async with app.run_test(size=(120, 40)) as pilot:
        plan = app.query_one(PlanPane)
        await pilot.press("down")  # item 1: DO_CHANGE_SPEED
        await pilot.pause()
        assert header(app, "param2") == "speed m/s" and header(app, "param1") == "speed type"
        assert plan.table.get_cell_at((1, 2)).plain == ""  # no position: blank, not 0.0000000
        assert plan.table.get_cell_at((1, 5)).plain == "2.0"
        await pilot.press("down")  # a waypoint
        await pilot.pause()
        assert (header(app, "param2"), header(app, "param1"), header(app, "param4")) == ("accept m", "hold s", "yaw deg")
        table = plan.table
        widths = sum(c.get_render_width(table) for c in table.columns.values())
        assert widths <= table.scrollable_content_region.width, "the yaw column is cut"
        # the summary times the legs at the speed it states
        assert "at 2 m/s" in summary(app)
        assert f"~{format_flight_time(plan.editor.stats().time_s)} at 2 m/s" in summary(app)


async def test_a_position_off_the_earth_is_pointed_at_not_measured():
    app = planner_app()
    async with app.run_test(size=(120, 40)) as pilot:
        plan = app.query_one(PlanPane)
        await pilot.press("a", "a", "down", "right", "e")  # item 1, lat
        await enter_text(pilot, app, "200")
        text = summary(app)
        assert "item 1 is not on Earth" in text and " m  ~" not in text
        assert plan.editor.stats().bad_item == 1


async def test_a_cell_edit_typed_in_one_burst_is_applied_as_typed():
    from tests.groundnav.ui.test_params_screen import send_burst

    app = planner_app()
    async with app.run_test(size=SIZE) as pilot:
        plan = app.query_one(PlanPane)
        await pilot.press("a", "right", "right", "right")  # the alt column
        await send_burst(pilot, app, "e", "backspace", "2", "2", ".", "5", "enter")
        assert plan.editor.items[0].alt_m == 22.5


async def test_wp_load_asks_before_discarding_unsaved_edits(tmp_path: Path):
    app = planner_app()
    async with app.run_test(size=SIZE) as pilot:
        plan = app.query_one(PlanPane)
        await pilot.press("a", "a")
        other = tmp_path / "other.plan"
        app.run_command_line(f"wp save {other}")
        await pilot.pause()
        await pilot.press("a")  # an unsaved third item
        app.run_command_line(f"wp load {other}")
        await pilot.pause()
        await pilot.press("n")
        await pilot.pause()
        assert len(plan.editor.items) == 3 and plan.dirty  # kept
        app.run_command_line(f"wp load {other}")
        await pilot.pause()
        await pilot.press("y")
        await pilot.pause()
        assert len(plan.editor.items) == 2 and not plan.dirty


async def test_fence_and_rally_are_planned_from_the_command_line_at_the_selected_item_and_undone():
    app = planner_app()
    async with app.run_test(size=SIZE) as pilot:
        plan = app.query_one(PlanPane)
        await pilot.press("a", "a")  # two waypoints, the cursor on the second
        at = plan.editor.items[1]
        app.run_command_line("fence square 200")
        app.run_command_line("fence circle 15 out")
        app.run_command_line("rally add 12")
        await pilot.pause()
        fence, rally = plan.editor.mission.fence, plan.editor.mission.rally
        (square,) = fence.polygons
        assert square.inclusion and len(square.vertices) == 4
        (circle,) = fence.circles
        assert (circle.inclusion, circle.radius_m, circle.lat_deg, circle.lon_deg) == (False, 15.0, at.lat_deg, at.lon_deg)
        assert [(p.lat_deg, p.lon_deg, p.alt_m) for p in rally.points] == [(at.lat_deg, at.lon_deg, 12.0)]
        view = plan.query_one("LocalMap").view
        assert len(view.fence_polygons_ne_m) == 1 and len(view.fence_circles_ne_m) == 1 and len(view.rally_ne_m) == 1
        assert app.run_command_line("fence circle -3") is None  # refused with the reason, nothing added
        app.run_command_line("fence clear")
        await pilot.pause()
        assert plan.editor.mission.fence is None and plan.editor.mission.rally is not None
        await pilot.press("u")
        assert plan.editor.mission.fence == fence


async def test_fence_vertices_circles_and_rally_points_are_edited_by_keys_in_fence_mode_and_undone():
    from groundnav.model.geodesy import geodetic_to_local_ne

    app = planner_app()
    async with app.run_test(size=SIZE) as pilot:
        plan = app.query_one(PlanPane)
        await pilot.press("a")
        app.run_command_line("fence square 100")
        app.run_command_line("fence circle 20")
        app.run_command_line("rally add 15")
        await pilot.press("f")
        assert plan.fence_mode and not plan.table.display
        table = plan.fence_table
        assert [r.ref.text for r in table.fence_rows] == ["P1.1", "P1.2", "P1.3", "P1.4", "C1", "R1"]
        square = plan.editor.mission.fence.polygons[0]
        await pilot.press("home", "a")  # a vertex after P1.1, halfway to P1.2; the cursor follows it
        assert len(plan.editor.mission.fence.polygons[0].vertices) == 5 and table.cursor_ref.text == "P1.2"
        await pilot.press("shift+up", "shift+up", "shift+right")  # 2 m north, 1 m east
        new = plan.editor.mission.fence.polygons[0].vertices[1]
        halfway = geodetic_to_local_ne(*new, *square.vertices[0])
        assert halfway == (pytest.approx(2.0, abs=0.01), pytest.approx(51.0, abs=0.01))
        await pilot.press("x")
        assert plan.editor.mission.fence.polygons[0] == square
        await pilot.press("t")  # P1 becomes keep-out
        assert not plan.editor.mission.fence.polygons[0].inclusion
        assert "keep out" in str(table.get_row_at(1)[1])
        table.select_ref(FenceRef("circle", 0))
        await pilot.press("right", "right", "right", "enter")  # the radius cell
        await enter_text(pilot, app, "35")
        assert plan.editor.mission.fence.circles[0].radius_m == 35.0
        table.select_ref(FenceRef("rally", 0))
        await pilot.press("left", "left", "enter")  # the latitude cell
        await enter_text(pilot, app, "47.4")
        assert plan.editor.mission.rally.points[0].lat_deg == 47.4
        view = plan.query_one("LocalMap").view
        assert view.fence_polygons_ne_m[0][0] is False and view.fence_circles_ne_m[0][3] == 35.0
        await pilot.press("x")  # the rally point goes
        assert plan.editor.mission.rally is None
        for _ in range(4):
            await pilot.press("u")
        assert plan.editor.mission.fence.polygons[0].inclusion and plan.editor.mission.rally is not None
        await pilot.press("f")
        assert not plan.fence_mode and plan.table.display and not table.display


async def test_fence_edit_commands_address_rows_and_refuse_what_does_not_exist():
    app = planner_app()
    async with app.run_test(size=SIZE) as pilot:
        plan = app.query_one(PlanPane)
        await pilot.press("a")
        app.run_command_line("fence square 100")
        app.run_command_line("fence move P1.3 47.4 8.55")
        app.run_command_line("fence out P1")
        app.run_command_line("fence insert P1.4")
        await pilot.pause()
        polygon = plan.editor.mission.fence.polygons[0]
        assert polygon.vertices[2] == (47.4, 8.55) and not polygon.inclusion and len(polygon.vertices) == 5
        app.run_command_line("fence delete P2")
        await pilot.pause()
        assert "the plan has no P2" in str(plan.query_one("#plan-error").render())
        app.run_command_line("rally delete P1")
        await pilot.pause()
        assert "use fence" in str(plan.query_one("#plan-error").render())
        assert plan.editor.mission.fence.polygons[0] == polygon


async def test_moving_the_fence_tables_cursor_does_not_redraw_the_plan():
    """The waypoint table's highlight handler once took the fence table's events too: every cursor move
    redrew both tables, which moved the cursor again (57 redraws for three keys)."""
    app = planner_app()
    async with app.run_test(size=SIZE) as pilot:
        plan = app.query_one(PlanPane)
        await pilot.press("a")
        app.run_command_line("fence square 100")
        await pilot.press("f")
        redraws = []
        redraw = plan.refresh_view
        plan.refresh_view = lambda: (redraws.append(1), redraw())
        await pilot.press("down", "down", "down")
        await pilot.pause(0.5)
        assert redraws == [] and plan.fence_table.cursor_ref.text == "P1.4"
