"""The parameters screen: search, checked edits with echo, file load with a diff review, save."""

from pathlib import Path

from groundnav.ui.app import GroundnavApp
from groundnav.formats.params import read_params
from groundnav.ui.screens.param_diff import ParamDiffScreen
from groundnav.ui.screens.params import check_value
from groundnav.ui.session import Outcome
from groundnav.ui.views import ParamView

from tests.groundnav.ui.fakes import ScriptedSession
from tests.groundnav.ui.frozen import flying_snapshot

SIZE = (120, 40)


def params_app() -> tuple[GroundnavApp, ScriptedSession]:
    session = ScriptedSession(flying_snapshot())
    session.outcome = Outcome(True, "confirmed: vehicle echoed 4")
    return GroundnavApp(session=session, start_screen="params"), session


def test_values_are_checked_against_type_and_range():
    radius = ParamView("NAV_ACC_RAD", 3.0, min_value=0.5, max_value=50.0)
    assert check_value(radius, 10.0) == ""
    assert check_value(radius, 0.1) == "NAV_ACC_RAD: 0.1 is outside its range [0.5, 50]"
    assert "outside its range [0.5, 50]" in check_value(radius, 51.0)
    assert "integer" in check_value(ParamView("SYS_AUTOSTART", 4001.0, is_int=True), 2.5)


async def test_search_filters_the_list():
    app, _ = params_app()
    async with app.run_test(size=SIZE) as pilot:
        table = app.query_one("#params-table")
        assert table.row_count == 5
        await pilot.press("slash")
        app.query_one("#params-search").value = "mpc"
        await pilot.pause()
        assert table.row_count == 1


async def test_edit_sends_and_reports_the_echo():
    app, session = params_app()
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("down", "enter")  # MPC_XY_CRUISE
        app.query_one("#params-edit").value = "4"
        await pilot.press("enter")
        await pilot.pause()
        assert session.param_sets == [("MPC_XY_CRUISE", 4.0)]
        assert "confirmed" in str(app.query_one("#params-status").render())


async def test_out_of_range_edit_is_refused_before_sending():
    app, session = params_app()
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("down", "enter")
        app.query_one("#params-edit").value = "99"
        await pilot.press("enter")
        await pilot.pause()
        assert session.param_sets == []
        assert "MPC_XY_CRUISE: 99 is outside its range [0.5, 20]" in str(app.query_one("#params-status").render())


async def test_param_file_load_shows_a_diff_and_sends_only_the_selection(tmp_path: Path):
    path = tmp_path / "tuned.params"
    path.write_text("1\t1\tMPC_XY_CRUISE\t3.5\t9\n1\t1\tNAV_ACC_RAD\t3.0\t9\nMIS_TAKEOFF_ALT,7\nNO_SUCH_PARAM 1\n")
    app, session = params_app()
    async with app.run_test(size=SIZE) as pilot:
        app.run_command_line(f"param load {path}")
        await pilot.pause()
        assert isinstance(app.screen, ParamDiffScreen)
        names = [c.name for c in app.screen.changes]
        assert names == ["MPC_XY_CRUISE", "MIS_TAKEOFF_ALT", "NO_SUCH_PARAM"]  # NAV_ACC_RAD already matches
        assert session.param_sets == []  # nothing is sent before the review
        await pilot.press("down", "space", "s")  # deselect MIS_TAKEOFF_ALT
        await pilot.pause()
        assert session.param_sets == [("MPC_XY_CRUISE", 3.5)]


async def test_save_writes_every_parameter(tmp_path: Path):
    app, _ = params_app()
    async with app.run_test(size=SIZE) as pilot:
        app.run_command_line(f"param save {tmp_path / 'out.params'}")
        await pilot.pause()
        saved = {e.name: e.value for e in read_params(tmp_path / "out.params")}
        assert saved["SYS_AUTOSTART"] == 4001.0 and saved["MPC_XY_CRUISE"] == 2.0 and len(saved) == 5


async def send_burst(pilot, app, *keys: str) -> None:
    """Post keys all at once, as a terminal delivers a fast burst (tmux send-keys), then let them settle.

    A one-character key is typed as that character (its key name as Textual spells it: "." is
    "."); longer ones are key names ("backspace", "enter").
    """
    import unicodedata

    from textual import events

    for key in keys:
        if len(key) == 1:
            name = key if key.isalnum() else unicodedata.name(key).lower().replace(" ", "_")
            app.post_message(events.Key(name, key))
        else:
            app.post_message(events.Key(key, None))
    await pilot.pause(0.3)


async def test_a_fast_burst_of_keys_edits_the_value_as_typed():
    """Backspace and Enter are bindings; they must not overtake the digits typed around them."""
    app, session = params_app()
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("e")  # MIS_TAKEOFF_ALT, "5" selected
        await send_burst(pilot, app, "backspace", "7", ".", "5", "enter")
        assert session.param_sets == [("MIS_TAKEOFF_ALT", 7.5)]
        await pilot.press("e")
        await send_burst(pilot, app, "end", "backspace", "backspace", "backspace", "6", ".", "5", "left", "left", "backspace", "1", "enter")
        assert session.param_sets[-1] == ("MIS_TAKEOFF_ALT", 1.5)


async def test_keys_typed_with_the_edit_key_in_one_burst_reach_the_field():
    """`e` and the value in one burst: the keys after `e` were already on their way to the table."""
    app, session = params_app()
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        await send_burst(pilot, app, "e", "backspace", "7", ".", "5", "enter")
        assert session.param_sets == [("MIS_TAKEOFF_ALT", 7.5)]


async def test_every_vehicle_parameter_shows_range_units_and_description_from_its_metadata():
    # The vehicle's own metadata file, fetched by groundnav's FTP client and merged into the
    # views as the live session does; the vehicle's own table is the truth to compare with.
    from groundnav.protocol.param_fetch import MetadataFetch
    from groundnav.ui.live import _with_meta
    from groundnav.ui.views import Snapshot
    from tests.groundnav.mission_harness import LossyLink
    from tests.groundnav.test_param_fetch import Served
    from vehicle_sim.autopilot.params import PARAMS, ParamStore
    from vehicle_sim.mavlink.ftp import FtpService
    from vehicle_sim.mavlink.metadata import ftp_files

    meta = LossyLink().run(MetadataFetch(1), Served(FtpService(ftp_files()))).params
    store = ParamStore()
    views = tuple(sorted((_with_meta(ParamView(p.name, store[p.name], p.type == 6), meta.get(p.name)) for p in PARAMS),
                         key=lambda v: v.name))
    app = GroundnavApp(session=ScriptedSession(Snapshot(params=views, params_expected=len(views))), start_screen="params")
    async with app.run_test(size=(160, 50)) as pilot:
        await pilot.pause()
        table = app.query_one("#params-table")
        assert table.row_count == len(PARAMS)
        for p in PARAMS:
            row = [str(c) for c in table.get_row(p.name)]
            assert row[3] == f"{p.min:g}..{p.max:g}", p.name
            assert row[4] == p.unit and row[5] == p.description, p.name
        assert str(table.get_row("NAV_DLL_ACT")[1]) == "2 (Return to launch)"
        table.move_cursor(row=[v.name for v in views].index("NAV_DLL_ACT"))
        await pilot.pause()
        detail = str(app.query_one("#params-detail").render())
        assert "COM_DL_LOSS_T" in detail and "values: 0 None, 1 Hold, 2 Return to launch, 3 Land" in detail
        # an out-of-range edit names the vehicle's range and sends nothing
        assert not app.query_one("#params").request_set("NAV_ACC_RAD", -1.0)
        assert app.session.param_sets == []
        assert "NAV_ACC_RAD: -1 is outside its range [0.05, 200] m" in str(app.query_one("#params-status").render())
