"""The README's quick-start flow through the TUI, key by key, at 80x24 and 120x40.

`groundnav demo` opens missions/loop.plan; then 2 (plan), ctrl+w (upload), 1 (fly), a y (arm),
m y (start the mission) and ctrl+q (quit, asked while armed). The vehicle is scripted here;
test_demo.py runs the same start against the real simulator.
"""

from dataclasses import replace
from pathlib import Path

import pytest

from groundnav.formats.mission_file import load_mission
from groundnav.ui.app import GroundnavApp
from groundnav.ui.screens.plan import PlanPane
from groundnav.ui.widgets.confirm import ConfirmDialog

from tests.groundnav.ui.fakes import ScriptedSession
from tests.groundnav.ui.frozen import flying_snapshot

LOOP = Path(__file__).parents[3] / "missions" / "loop.plan"


@pytest.mark.parametrize("size", [(80, 24), (120, 40)], ids=lambda s: f"{s[0]}x{s[1]}")
async def test_quick_start_flow_uploads_arms_starts_and_quits(size):
    snap = flying_snapshot()
    on_ground = replace(snap, status=replace(snap.status, armed=False, mode="HOLD"))
    session = ScriptedSession(on_ground)
    app = GroundnavApp(session=session, mission=load_mission(LOOP), mission_path=LOOP)
    async with app.run_test(size=size) as pilot:
        plan = app.query_one(PlanPane)
        await pilot.press("2", "ctrl+w")
        await pilot.pause()
        assert session.uploads and session.uploads[0].items == plan.editor.items
        assert "upload: ACCEPTED" in str(app.query_one("#plan-result").render())
        await pilot.press("1", "a")
        assert isinstance(app.screen, ConfirmDialog)
        await pilot.press("y", "m")
        assert isinstance(app.screen, ConfirmDialog)
        await pilot.press("y")
        await pilot.pause()
        assert [c.action for c in session.commands] == ["arm", "mission_start"]
        session.snap = snap  # armed, flying the mission
        await pilot.pause(0.25)
        await pilot.press("ctrl+q")
        assert isinstance(app.screen, ConfirmDialog) and "ARMED" in app.screen.detail
        await pilot.press("y")
    assert not app.is_running
