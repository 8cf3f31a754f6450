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


def live_sized_health() -> GroundnavApp:
    """A live vehicle's health screen: a dozen sources, every sensor present, several findings."""
    from groundnav.ui.views import RatioView, SensorView

    snap = flying_snapshot()
    ratios = tuple(RatioView(f"Source {i}", 0.1 * i, f"src{i}_tr {0.1 * i:.2f}") for i in range(12))
    sensors = tuple(SensorView(f"Sensor {i}", True, True, i % 5 != 0) for i in range(16))
    health = replace(snap.health, ratios=ratios, sensors=sensors, findings=snap.health.findings * 3,
                     arming_reasons=("Arming denied: GPS fix too low", "Preflight Fail: height estimate not stable"))
    return GroundnavApp(session=ScriptedSession(replace(snap, health=health)), start_screen="health", refresh_period_s=3600.0)


def screen_text(app: GroundnavApp) -> str:
    from tests.groundnav.ui.snapshot import svg_to_text

    return svg_to_text(app.export_screenshot())


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
async def test_health_screen_scrolls_to_every_section_by_keys(size):
    app = live_sized_health()
    async with app.run_test(size=size) as pilot:
        await pilot.pause()
        left = app.query_one("#health-left")
        assert app.focused is left
        assert_inside(left, app.health)
        assert "Arming checks" not in screen_text(app)  # too long for the screen ...
        await pilot.press("pagedown")
        await pilot.pause()
        assert left.scroll_y > 0  # ... so PageDown scrolls
        await pilot.press("end")
        await pilot.pause()
        text = screen_text(app)
        assert "Arming checks" in text and "Preflight Fail" in text and "Vibration" in text
        await pilot.press("home")
        await pilot.pause()
        assert "Source 0" in screen_text(app)
        await pilot.press("tab")
        assert app.focused is app.query_one("#health-plots")


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
async def test_plan_screen_shows_every_item_and_the_transfer_row(size):
    app = lost_link_app("plan")
    async with app.run_test(size=size) as pilot:
        await pilot.pause()
        table = app.plan.table
        assert table.scrollable_content_region.height >= table.row_count + 1  # header + every item
        for part in ("#plan-summary", "#plan-error", "#plan-transfer"):
            assert_inside(app.plan.query_one(part), app.plan)


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
@pytest.mark.parametrize("screen", PANES)
async def test_a_starting_vehicle_shows_why_and_blank_values_never_nan(screen, size):
    """The simulator's first run heartbeats MAV_STATE_BOOT for a minute while its kernels compile."""
    import math

    from groundnav.ui.views import AttitudeView, FlightView, HealthView, Snapshot, StatusView

    nan = math.nan
    snap = Snapshot(status=StatusView(link_state="ok", mode="UNKNOWN(0.0)", booting=True),
                    attitude=AttitudeView(nan, nan, nan), flight=FlightView(),
                    health=HealthView(innovations=(("gps_p_inn", (nan, nan)),)))
    app = GroundnavApp(session=ScriptedSession(snap), start_screen=screen, refresh_period_s=3600.0)
    async with app.run_test(size=size) as pilot:
        app.poll()
        await pilot.pause()
        text = screen_text(app)
        assert "vehicle starting (compiling, first run only)" in text
        for never in ("nan", "UNKNOWN", "????", "HDG ?"):
            assert never not in text, f"{never!r} on the {screen} screen:\n{text}"


async def test_an_idle_vehicle_repaints_nothing_when_nothing_shown_changes():
    """Noise below the digits shown (a vehicle at rest) must not redraw the fly screen every poll."""
    import random

    from groundnav.ui.widgets.attitude import AttitudeIndicator
    from groundnav.ui.widgets.local_map import LocalMap
    from groundnav.ui.widgets.status_line import StatusLine

    rng = random.Random(1)

    class Jittering(ScriptedSession):
        def snapshot(self):
            s = self.snap
            e = lambda: rng.uniform(-1e-5, 1e-5)  # noqa: E731 - far below 0.1 deg, 1 cm, 1e-7 deg
            return replace(
                s,
                status=replace(s.status, heartbeat_age_s=rng.uniform(0.0, 0.9), battery_v=s.status.battery_v + e()),
                attitude=replace(s.attitude, roll_rad=s.attitude.roll_rad + e(), yaw_rad=s.attitude.yaw_rad + e()),
                flight=replace(s.flight, alt_rel_m=s.flight.alt_rel_m + e(), climb_mps=e()),
                map=replace(s.map, vehicle_ne_m=(30.0 + e(), 15.4 + e())),
            )

    app = GroundnavApp(session=Jittering(flying_snapshot()), mission=loop_mission(), refresh_period_s=3600.0)
    async with app.run_test(size=(120, 40)) as pilot:
        app.poll()
        await pilot.pause(0.2)
        widgets = [app.query_one(AttitudeIndicator), app.query_one(FlightPanel), app.query_one(StatusLine), app.query_one(LocalMap)]
        painted: list[str] = []
        for w in widgets:
            render = w.render
            w.render = lambda w=w, render=render: (painted.append(type(w).__name__), render())[1]
        for _ in range(10):
            app.poll()
            await pilot.pause(0.02)
        assert painted == []
