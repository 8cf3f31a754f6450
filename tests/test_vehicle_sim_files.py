"""Crafted files on the vehicle side (issue 21 item 6): a clear error, never a traceback."""

from __future__ import annotations

import json
import os
import time

import pytest

from vehicle_sim.autopilot.params import ParamStore
from vehicle_sim.evaluation.mission_file import MissionFileError, read_mission_file
from vehicle_sim.evaluation.scenarios import load_scenario_file
from vehicle_sim.files import MAX_LOG_BYTES, UnreadableFile, atomic_writer, read_bytes, write_text_atomic
from vehicle_sim.replay.formats import detect_format
from vehicle_sim.replay.logdata import LogReadError
from vehicle_sim.replay.report import write_json
from vehicle_sim.scenario import load_scenario
from vehicle_sim.world.config import ConfigError

DEEP = "[" * 100_000 + "]" * 100_000


def zero_link(tmp_path, name):
    link = tmp_path / name
    link.symlink_to("/dev/zero")
    return link


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ("a = " + DEEP, "nested deeper than 64 levels"),
        ("[wind]\nmean_speed_mps = " + "1" * 5000, "more than 100 digits"),
        ("a" + ".a" * 100_000 + " = 1", "dotted key of more than 64 levels"),
    ],
)
def test_scenario_toml_limits(tmp_path, text, reason):
    path = tmp_path / "s.toml"
    path.write_text(text)
    for load in (load_scenario, load_scenario_file):
        with pytest.raises(ConfigError, match=reason):
            load(path)


def test_scenario_toml_that_is_a_device_is_refused(tmp_path):
    with pytest.raises(ConfigError, match="not a regular file"):
        load_scenario(zero_link(tmp_path, "z.toml"))


@pytest.mark.parametrize(
    ("name", "text", "reason"),
    [
        ("deep.plan", DEEP, "nested deeper than 64 levels"),
        ("digits.plan", '{"fileType": "Plan", "version": 1' + "0" * 5000 + "}", "more than 100 digits"),
        ("long.waypoints", "QGC WPL 110\n0 1 0 16 0 0 0 0 " + "4" * 5000 + " 8 488 1\n", "long.waypoints:2: a number"),
    ],
)
def test_mission_file_limits(tmp_path, name, text, reason):
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(MissionFileError, match=reason):
        read_mission_file(path)


def test_mission_file_that_is_a_device_is_refused(tmp_path):
    with pytest.raises(MissionFileError, match="not a regular file"):
        read_mission_file(zero_link(tmp_path, "z.plan"))


def test_params_file_limits(tmp_path):
    with pytest.raises(ValueError, match="not a regular file"):
        ParamStore().load_file(zero_link(tmp_path, "z.params"))
    big = tmp_path / "big.params"
    with open(big, "wb") as f:
        f.truncate(2 * 1024 * 1024)
    with pytest.raises(ValueError, match="larger than the 1 MiB limit"):
        ParamStore().load_file(big)


def test_log_that_is_a_device_or_fifo_is_refused_without_reading(tmp_path):
    with pytest.raises(LogReadError, match="not a regular file"):
        detect_format(zero_link(tmp_path, "z.ulg"))
    fifo = tmp_path / "pipe.bin"
    os.mkfifo(fifo)
    start = time.monotonic()
    with pytest.raises(LogReadError, match=r"a pipe"):
        detect_format(fifo)
    assert time.monotonic() - start < 1.0


def test_log_size_is_bounded(tmp_path):
    big = tmp_path / "big.ulg"
    with open(big, "wb") as f:
        f.truncate(MAX_LOG_BYTES + 1)
    with pytest.raises(LogReadError, match="larger than the 2 GiB limit"):
        detect_format(big)
    assert read_bytes(big, MAX_LOG_BYTES + 1, head_bytes=4) == b"\0" * 4


def test_writes_follow_a_symlink_and_keep_it(tmp_path):
    (tmp_path / "out").mkdir()
    target = tmp_path / "out" / "summary.json"
    link = tmp_path / "summary.json"
    link.symlink_to(target)
    write_json(link, [{"estimator": "srcdkf"}], as_list=False)
    assert link.is_symlink() and json.loads(target.read_text()) == {"estimator": "srcdkf"}
    assert [p.name for p in (tmp_path / "out").iterdir()] == ["summary.json"]


def test_a_failed_write_keeps_the_old_file(tmp_path):
    path = tmp_path / "table.csv"
    write_text_atomic(path, "old\n")
    with pytest.raises(RuntimeError), atomic_writer(path, newline="") as f:
        f.write("half")
        raise RuntimeError("disk full")
    assert path.read_text() == "old\n" and [p.name for p in tmp_path.iterdir()] == ["table.csv"]


def test_unreadable_file_is_a_value_error_naming_file_and_line():
    error = UnreadableFile("m.plan", "nested deeper than 64 levels", line=3)
    assert isinstance(error, ValueError) and str(error) == "m.plan:3: nested deeper than 64 levels"


def test_campaign_and_nav_profile_files_are_bounded_too(tmp_path):
    from vehicle_sim.campaign.spec import load as load_campaign
    from vehicle_sim.nav.profile import ProfileError
    from vehicle_sim.nav.profile import load as load_profile

    deep = tmp_path / "deep.toml"
    deep.write_text("a = " + DEEP)
    with pytest.raises(ConfigError, match="nested deeper than 64 levels"):
        load_campaign(deep)
    with pytest.raises(ProfileError, match="not a regular file"):
        load_profile(zero_link(tmp_path, "z.toml"))


def test_run_names_a_device_given_as_params_or_scenario(tmp_path, capsys):
    from vehicle_sim.cli import main

    for option in ("--params", "--scenario"):
        assert main(["run", option, str(zero_link(tmp_path, f"z{option}"))]) == 2
        assert "is not a regular file" in capsys.readouterr().err  # said "not found"
