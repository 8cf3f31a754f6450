"""Text snapshots of the main screens with frozen data (see snapshot.py), at 80x24 and 120x40."""

from dataclasses import replace

import pytest

from groundnav.ui.app import GroundnavApp
from tests.groundnav.ui.fakes import ScriptedSession
from tests.groundnav.ui.frozen import flying_snapshot, loop_mission
from tests.groundnav.ui.snapshot import assert_matches_snapshot, settled_screenshot

SIZES = [(80, 24), (120, 40)]


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
@pytest.mark.parametrize("screen", ["fly", "plan", "health", "params"])
async def test_main_screens_match_their_snapshots(screen, size):
    app = GroundnavApp(session=ScriptedSession(flying_snapshot()), mission=loop_mission(), start_screen=screen,
                       refresh_period_s=3600.0)
    async with app.run_test(size=size) as pilot:
        app.poll()  # two polls: the plots refresh every other one
        assert_matches_snapshot(await settled_screenshot(pilot), f"{screen}_screen_{size[0]}x{size[1]}")


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
async def test_link_lost_snapshot_shows_the_banner(size):
    snap = flying_snapshot()
    snap = replace(snap, status=replace(snap.status, link_state="lost", heartbeat_age_s=4.0))
    app = GroundnavApp(session=ScriptedSession(snap), mission=loop_mission(), refresh_period_s=3600.0)
    async with app.run_test(size=size) as pilot:
        assert_matches_snapshot(await settled_screenshot(pilot), f"fly_link_lost_{size[0]}x{size[1]}")
