"""The plan screen driven by keys through Textual's Pilot."""

from pathlib import Path

from groundnav.formats.mission_file import load_mission
from groundnav.model.mission import Mission, planned_home
from groundnav.ui.app import GroundnavApp
from groundnav.ui.session import Outcome
from groundnav.ui.widgets.mission_table import ERROR_STYLE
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
        await pilot.press("x", "x", "ctrl+o")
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
        assert len(plan.editor.items) == 1
        assert "cannot open" in str(app.query_one("#plan-error").render())


async def test_crafted_plan_is_an_error_line_not_an_exit(tmp_path: Path):
    deep = tmp_path / "deep.plan"
    deep.write_text("[" * 100_000 + "]" * 100_000)  # RecursionError ended the TUI (issue 21)
    app = planner_app()
    async with app.run_test(size=SIZE) as pilot:
        plan = app.query_one(PlanPane)
        await pilot.press("a")
        app.run_command_line(f"wp load {deep}")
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
