"""Every screen fits 80x24 (and a larger terminal) without losing the status line, banner or key hints."""

from dataclasses import replace

import pytest
from textual.widget import Widget

from groundnav.ui.app import PANES, GroundnavApp
from groundnav.ui.widgets.flight_panel import FlightPanel
from groundnav.ui.widgets.key_hints import GAP, KeyHints, pack_hints
from tests.groundnav.ui.fakes import ScriptedSession
from tests.groundnav.ui.frozen import flying_snapshot, loop_mission

SIZES = [(80, 24), (120, 40)]


def lost_link_app(screen: str) -> GroundnavApp:
    """The busiest top of the screen: status line plus the link-lost banner."""
    snap = flying_snapshot()
    snap = replace(snap, status=replace(snap.status, link_state="lost", heartbeat_age_s=4.0))
    return GroundnavApp(session=ScriptedSession(snap), mission=loop_mission(), start_screen=screen,
                        refresh_period_s=3600.0)


def assert_inside(widget: Widget, outer: Widget) -> None:
    assert outer.region.contains_region(widget.region), f"{widget} at {widget.region} is cut by {outer} at {outer.region}"


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
@pytest.mark.parametrize("screen", PANES)
async def test_screen_keeps_status_line_banner_and_every_key_hint(screen, size):
    app = lost_link_app(screen)
    async with app.run_test(size=size) as pilot:
        await pilot.pause()
        hints = app.query_one(KeyHints)
        for widget in (app.status_line, app.banner, hints):
            assert_inside(widget, app.screen)
        status = app.status_line.render().plain
        assert len(status) <= app.status_line.content_size.width
        for field in ("LINK LOST", "MISSION", "ARMED", "3D", "15.9V 71%", "EST amber", "WP 3/6 15m", "1:23"):
            assert field in status
        banner = app.banner.render().plain
        assert len(banner) <= size[0]
        assert "COMMUNICATION LOST (no heartbeat" in banner and banner.rstrip().endswith(("waiting", "waiting for the link"))
        width = hints.content_size.width
        rows = pack_hints(hints.hints(), width)
        assert hints.region.height == len(rows)
        assert all(sum(len(k) + 1 + len(d) for k, d in row) + GAP * (len(row) - 1) <= width for row in rows)
        assert {"Fly", "Plan", "Health", "Params", "Command", "Help"} <= {d for _, d in hints.hints()}


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
async def test_fly_screen_shows_every_flight_figure_and_log_lines(size):
    app = lost_link_app("fly")
    async with app.run_test(size=size) as pilot:
        await pilot.pause()
        panel = app.query_one(FlightPanel)
        assert panel.region.height == 7
        assert_inside(panel, app.query_one("#fly-left"))
        assert_inside(app.query_one("#fly-left"), app.fly)
        assert app.messages_log.content_region.height >= 4
        assert_inside(app.messages_log, app.fly)


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
async def test_health_screen_shows_its_whole_status_text(size):
    app = lost_link_app("health")
    async with app.run_test(size=size) as pilot:
        await pilot.pause()
        status = app.health.query_one("#health-status")
        assert_inside(status, app.query_one("#health-left"))
        assert_inside(app.query_one("#health-left"), app.health)
        assert "Arming denied" in str(status.render())


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
async def test_plan_screen_shows_every_item_and_the_transfer_row(size):
    app = lost_link_app("plan")
    async with app.run_test(size=size) as pilot:
        await pilot.pause()
        table = app.plan.table
        assert table.scrollable_content_region.height >= table.row_count + 1  # header + every item
        for part in ("#plan-summary", "#plan-error", "#plan-transfer"):
            assert_inside(app.plan.query_one(part), app.plan)
