"""App-level behaviour: command line with confirmation, link-loss banner, help, keys."""

from groundnav.ui.app import GroundnavApp
from groundnav.ui.screens.help import HelpScreen
from groundnav.ui.session import Outcome, UrgentEvent
from groundnav.ui.views import LINK_LOST, LINK_OK, LogLine, Snapshot, StatusView
from groundnav.ui.widgets.confirm import ConfirmDialog
from groundnav.ui.widgets.link_banner import LinkBanner

from tests.groundnav.ui.fakes import ScriptedSession

SIZE = (140, 40)


def linked(state: str = LINK_OK, mode: str = "HOLD") -> Snapshot:
    return Snapshot(status=StatusView(link_state=state, mode=mode, heartbeat_age_s=0.4))


async def type_command(pilot, text: str) -> None:
    """Open the command line with ':', fill it (at once: each simulated key costs an idle wait), Enter."""
    await pilot.press("colon")
    pilot.app.command_input.value = text
    await pilot.press("enter")
    await pilot.pause()


async def test_command_line_asks_before_arming_and_sends_on_yes():
    session = ScriptedSession(linked())
    app = GroundnavApp(session=session)
    async with app.run_test(size=SIZE) as pilot:
        await type_command(pilot, "arm")
        assert isinstance(app.screen, ConfirmDialog)
        assert session.commands == []
        await pilot.press("y")
        await pilot.pause()
        assert [c.action for c in session.commands] == ["arm"]
        assert not isinstance(app.screen, ConfirmDialog)


async def test_declined_mode_change_sends_nothing():
    session = ScriptedSession(linked())
    app = GroundnavApp(session=session)
    async with app.run_test(size=SIZE) as pilot:
        await type_command(pilot, "mode auto")
        assert isinstance(app.screen, ConfirmDialog)
        assert "MISSION" in app.screen.question
        await pilot.press("n")
        await pilot.pause()
        assert session.commands == []


async def test_flight_keys_go_through_the_same_confirmation():
    session = ScriptedSession(linked())
    app = GroundnavApp(session=session)
    async with app.run_test(size=SIZE) as pilot:
        for key, mode in (("r", "RTL"), ("l", "LAND"), ("h", "HOLD")):
            await pilot.press(key)
            assert isinstance(app.screen, ConfirmDialog)
            await pilot.press("enter")
            await pilot.pause()
            assert session.commands[-1].mode == mode
        await pilot.press("m", "escape")
        await pilot.pause()
        assert len(session.commands) == 3


async def test_commands_that_do_not_move_motors_run_without_asking(tmp_path):
    session = ScriptedSession(linked())
    app = GroundnavApp(session=session)
    async with app.run_test(size=SIZE) as pilot:
        await type_command(pilot, "screen plan")
        assert app.switcher.current == "plan"
        await type_command(pilot, "wp clear")
        assert not isinstance(app.screen, ConfirmDialog)
        assert [c.action for c in session.commands] == ["wp_clear"]


async def test_bad_command_line_is_reported_and_runs_nothing():
    session = ScriptedSession(linked())
    app = GroundnavApp(session=session)
    async with app.run_test(size=SIZE) as pilot:
        await type_command(pilot, "mode warp")
        assert not isinstance(app.screen, ConfirmDialog)
        assert session.commands == []
        assert app.messages_log.lines_added == 1


async def test_vehicle_refusal_is_shown_in_the_log():
    session = ScriptedSession(linked())
    session.outcome = Outcome(False, "arm: TEMPORARILY_REJECTED")
    app = GroundnavApp(session=session)
    async with app.run_test(size=SIZE) as pilot:
        await type_command(pilot, "arm")
        await pilot.press("y")
        await pilot.pause()
        text = "\n".join(line.text for line in app.messages_log.lines)
        assert "TEMPORARILY_REJECTED" in text


async def test_link_loss_banner_appears_and_clears_without_dismissing():
    session = ScriptedSession(linked())
    app = GroundnavApp(session=session)
    async with app.run_test(size=SIZE) as pilot:
        banner = app.query_one(LinkBanner)
        await pilot.pause(0.15)
        assert not banner.display
        session.snap = linked(LINK_LOST)
        await pilot.pause(0.25)
        assert banner.display and "COMMUNICATION LOST" in str(banner.render())
        assert app.screen is app.screen_stack[0]  # not modal: nothing to dismiss
        await pilot.press("2")  # keys keep working while the link is lost
        assert app.switcher.current == "plan"
        session.snap = linked(LINK_OK)
        await pilot.pause(0.25)
        assert not banner.display


async def test_urgent_link_loss_shows_before_the_next_poll():
    session = ScriptedSession(linked())
    app = GroundnavApp(session=session, refresh_period_s=60.0)
    async with app.run_test(size=SIZE) as pilot:
        banner = app.query_one(LinkBanner)
        session.urgent(UrgentEvent(LINK_LOST, LogLine(3.0, 2, "vehicle 1: link lost (no heartbeat for 3.0 s)")))
        await pilot.pause()
        assert banner.display
        assert app.messages_log.lines_added == 1
        session.urgent(UrgentEvent(LINK_OK, LogLine(5.0, 5, "vehicle 1: link regained after 5.0 s")))
        await pilot.pause()
        assert not banner.display


async def test_help_lists_every_binding_and_the_command_vocabulary():
    app = GroundnavApp()
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("question_mark")
        assert isinstance(app.screen, HelpScreen)
        text = "\n".join(str(s.render()) for s in app.screen.query("Static"))
        del text  # the tables render lazily; check the data the screen was built from
        keys = {desc for _, group in app.screen.key_groups for _, desc in group}
        assert {"Arm", "Add", "Undo", "Upload", "Search", "Quit", "Command"} <= keys
        names = {key: desc for _, group in app.screen.key_groups for key, desc in group}
        assert names[":"] == "Command" and names["? / f10"] == "Help" and names["/"] == "Search"
        assert not [k for k in names if any(word in k for word in ("question_mark", "colon", "slash"))]
        await pilot.press("escape")
        assert not isinstance(app.screen, HelpScreen)


def test_no_bare_letter_quits_and_every_binding_is_described():
    from groundnav.ui.screens.fly import FlyPane
    from groundnav.ui.screens.params import ParamsPane
    from groundnav.ui.screens.plan import PlanPane

    for owner in (GroundnavApp, FlyPane, PlanPane, ParamsPane):
        for binding in owner.BINDINGS:
            assert "quit" not in binding.action
            assert binding.description, f"{owner.__name__} {binding.key} has no description"


async def test_quit_asks_first_while_armed():
    from dataclasses import replace

    snap = linked()
    session = ScriptedSession(replace(snap, status=replace(snap.status, armed=True)))
    app = GroundnavApp(session=session)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause(0.15)
        await pilot.press("ctrl+q")
        assert isinstance(app.screen, ConfirmDialog) and "ARMED" in app.screen.detail
        await pilot.press("n")
        assert app.is_running
        await pilot.press("ctrl+q", "y")
    assert not app.is_running


async def test_command_line_completes_mavproxy_words():
    app = GroundnavApp()
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("colon", "w", "p", " ", "u")
        await pilot.pause()
        await pilot.press("right")
        assert app.command_input.value == "wp upload"


async def test_a_failing_snapshot_is_reported_once_and_the_app_keeps_running():
    class Broken(ScriptedSession):
        def snapshot(self):
            raise ValueError("corrupt field")

    app = GroundnavApp(session=Broken())
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause(0.35)
        assert app.is_running
        assert app.messages_log.lines_added == 1
        await pilot.press("2")
        assert app.switcher.current == "plan"


async def test_the_demo_quit_dialog_says_the_simulator_stops_with_the_vehicle_in_the_air():
    from dataclasses import replace

    from tests.groundnav.ui.frozen import flying_snapshot

    for stops, says, never in ((True, "Quitting stops the simulator", "keeps flying"), (False, "keeps flying", "simulator")):
        app = GroundnavApp(session=ScriptedSession(flying_snapshot()), quit_stops_vehicle=stops)
        async with app.run_test(size=(80, 24)) as pilot:
            await pilot.pause(0.15)
            await pilot.press("ctrl+q")
            detail = app.screen.detail
            assert isinstance(app.screen, ConfirmDialog) and "ARMED at 5.0 m in MISSION" in detail
            assert says in detail and never not in detail
            await pilot.press("n")


async def test_the_quit_dialog_names_the_vehicles_link_loss_action_when_its_parameters_are_known():
    from dataclasses import replace

    from groundnav.ui.views import ParamView
    from tests.groundnav.ui.frozen import flying_snapshot

    snap = flying_snapshot()
    snap = replace(snap, params=(*snap.params, ParamView("NAV_DLL_ACT", 2.0, is_int=True), ParamView("COM_DL_LOSS_T", 10.0, is_int=True)))
    app = GroundnavApp(session=ScriptedSession(snap))
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause(0.15)
        await pilot.press("ctrl+q")
        assert "then returns to launch after 10 s (NAV_DLL_ACT 2)" in app.screen.detail


async def test_f5_follows_the_next_vehicle_and_logs_which():
    session = ScriptedSession(linked())
    app = GroundnavApp(session=session)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("f5")
        await pilot.pause()
        assert session.vehicle_switches == 1
        assert any("following vehicle 2" in line.text for line in app.messages_log.lines)
