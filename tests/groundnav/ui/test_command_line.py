"""The `:` command line's Tab completion, driven by keys through Textual's Pilot."""

from groundnav.ui.app import GroundnavApp
from groundnav.ui.views import ParamView, Snapshot
from tests.groundnav.ui.fakes import ScriptedSession

SIZE = (120, 30)


def app_with_params(*names: str) -> GroundnavApp:
    snap = Snapshot(params=tuple(ParamView(n, 1.0) for n in names), params_expected=len(names))
    return GroundnavApp(session=ScriptedSession(snap))


async def open_line(pilot, text: str) -> None:
    """Open the command line and put `text` in it (at once: each simulated key costs an idle wait)."""
    await pilot.press("colon")
    pilot.app.command_input.value = text
    pilot.app.command_input.cursor_position = len(text)


async def test_tab_completes_a_verb_and_keeps_focus_in_the_line():
    app = GroundnavApp()
    async with app.run_test(size=SIZE) as pilot:
        await open_line(pilot, "disa")
        await pilot.press("tab")
        line = app.command_input
        assert line.value == "disarm "
        assert app.focused is line  # Tab did not move the focus away
        await pilot.press("u")
        assert line.value == "disarm u"


async def test_repeated_tab_lists_then_cycles_through_the_candidates():
    app = GroundnavApp()
    async with app.run_test(size=SIZE) as pilot:
        await open_line(pilot, "mode m")
        line = app.command_input
        await pilot.press("tab")
        assert line.value == "mode m"
        assert "manual" in line.border_title and "mission" in line.border_title
        await pilot.press("tab")
        assert line.value == "mode manual "
        assert "[manual]" in line.border_title
        await pilot.press("tab")
        assert line.value == "mode mission "
        await pilot.press("tab")
        assert line.value == "mode manual "  # wraps round
        await pilot.press("shift+tab")
        assert line.value == "mode mission "
        await pilot.press("x")  # typing ends the cycle
        assert line.border_title == ""
        assert line.value == "mode mission x"


async def test_tab_completes_parameter_names_from_the_downloaded_list():
    app = app_with_params("MPC_XY_CRUISE", "MPC_Z_VEL_MAX_UP", "NAV_ACC_RAD")
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        await open_line(pilot, "param set nav_a")
        await pilot.press("tab")
        assert app.command_input.value == "param set NAV_ACC_RAD "
        await open_line(pilot, "param show m")
        await pilot.press("tab")
        assert app.command_input.value == "param show MPC_"


async def test_tab_with_nothing_to_complete_says_so_and_changes_nothing():
    app = GroundnavApp()
    async with app.run_test(size=SIZE) as pilot:
        await open_line(pilot, "param set X")  # no parameter list downloaded
        await pilot.press("tab")
        assert app.command_input.value == "param set X"
        assert app.command_input.border_title == "no completions"


async def test_completed_line_runs_on_enter():
    session = ScriptedSession()
    app = GroundnavApp(session=session)
    async with app.run_test(size=SIZE) as pilot:
        await open_line(pilot, "screen pl")
        await pilot.press("tab", "enter")
        await pilot.pause()
        assert app.switcher.current == "plan"
