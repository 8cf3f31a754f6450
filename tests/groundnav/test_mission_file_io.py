"""load_mission / save_mission dispatch and the atomic save: a failure never truncates."""

from __future__ import annotations

import errno
import math
import os
import stat

import pytest

from groundnav.formats.files import write_text_atomic
from groundnav.formats.errors import FileFormatError
from groundnav.formats.mission_file import load_mission, save_mission
from groundnav.model.geofence import GeoFence
from groundnav.model.mission import Mission, planned_home, waypoint

MISSION = Mission(
    items=(waypoint(47.3981, 8.5459, 15.0), waypoint(47.3983, 8.5465, 20.0)),
    planned_home=planned_home(47.3977, 8.5456, 488.0),
)


@pytest.mark.parametrize("name", ["a.plan", "a.waypoints", "a.txt", "a.mission", "A.PLAN", "b.WayPoints"])
def test_save_then_load_by_extension(tmp_path, name):
    path = tmp_path / name
    save_mission(MISSION, path)
    assert load_mission(path) == MISSION


def test_extension_picks_the_format(tmp_path):
    save_mission(MISSION, tmp_path / "m.plan")
    save_mission(MISSION, tmp_path / "m.txt")
    assert (tmp_path / "m.plan").read_text().lstrip().startswith("{")
    assert (tmp_path / "m.txt").read_text().startswith("QGC WPL 110\n")


def test_plan_and_waypoints_convert_both_ways(tmp_path):
    save_mission(MISSION, tmp_path / "m.plan")
    save_mission(load_mission(tmp_path / "m.plan"), tmp_path / "m.waypoints")
    assert load_mission(tmp_path / "m.waypoints") == MISSION


def test_unknown_extension_is_refused(tmp_path):
    path = tmp_path / "m.kml"
    path.write_text("<kml/>")
    with pytest.raises(FileFormatError, match="unknown mission file extension '.kml'"):
        load_mission(path)
    with pytest.raises(ValueError, match="unknown mission file extension"):
        save_mission(MISSION, tmp_path / "m.json")
    assert not (tmp_path / "m.json").exists()


def test_missing_file_raises_os_error(tmp_path):
    with pytest.raises(FileNotFoundError):
        load_mission(tmp_path / "nope.plan")


def test_malformed_file_loads_nothing(tmp_path):
    path = tmp_path / "half.waypoints"
    path.write_text("QGC WPL 110\n0 1 0 16 0 0 0 0 47 8 400 1\n1 0 3 16 0 3 0 0 47.1 8.1 10 1\n2 0 3 16 0 3\n")
    with pytest.raises(FileFormatError) as info:
        load_mission(path)
    assert info.value.line == 4


def _leftovers(directory):
    return sorted(p.name for p in directory.iterdir() if p.name.endswith(".tmp"))


def test_failure_mid_write_keeps_the_old_file(tmp_path, monkeypatch):
    path = tmp_path / "field.plan"
    save_mission(MISSION, path)
    before = path.read_bytes()
    real_write = os.write

    def disk_full_after_a_few_bytes(fd, data):
        if os.readlink(f"/proc/self/fd/{fd}").endswith(".tmp"):
            real_write(fd, bytes(data[:10]))
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_write(fd, data)

    monkeypatch.setattr(os, "write", disk_full_after_a_few_bytes)
    changed = Mission(items=MISSION.items[:1], planned_home=MISSION.planned_home)
    with pytest.raises(OSError, match="No space left"):
        save_mission(changed, path)
    monkeypatch.undo()
    assert path.read_bytes() == before
    assert _leftovers(tmp_path) == []


def test_failure_at_fsync_or_rename_keeps_the_old_file(tmp_path, monkeypatch):
    path = tmp_path / "field.waypoints"
    save_mission(MISSION, path)
    before = path.read_bytes()
    for name in ("fsync", "replace"):
        def fail(*args, _name=name):
            raise OSError(errno.EIO, f"{_name} failed")

        monkeypatch.setattr(os, name, fail)
        with pytest.raises(OSError, match=f"{name} failed"):
            save_mission(Mission(), path)
        monkeypatch.undo()
        assert path.read_bytes() == before
        assert _leftovers(tmp_path) == []


def test_bad_content_fails_before_the_file_is_touched(tmp_path):
    path = tmp_path / "m.plan"
    save_mission(MISSION, path)
    before = path.read_bytes()
    broken = Mission(items=MISSION.items, fence=GeoFence(extra={"x": math.nan}))  # JSON has no NaN
    with pytest.raises(ValueError):
        save_mission(broken, path)
    assert path.read_bytes() == before
    assert _leftovers(tmp_path) == []


def test_atomic_write_keeps_permissions_and_replaces_content(tmp_path):
    path = tmp_path / "notes.txt"
    path.write_text("old")
    os.chmod(path, 0o640)
    write_text_atomic(path, "new\r\ncontent")
    assert path.read_bytes() == b"new\r\ncontent"
    assert stat.S_IMODE(path.stat().st_mode) == 0o640


def test_atomic_write_into_missing_directory_fails_cleanly(tmp_path):
    with pytest.raises(FileNotFoundError):
        write_text_atomic(tmp_path / "no" / "such.plan", "x")
    assert list(tmp_path.iterdir()) == []
