"""Crafted files (issue 21 item 6): every reader gives a clear error, writes follow symlinks."""

from __future__ import annotations

import os
import time

import pytest

from groundnav import cli
from groundnav.config import ConfigError, load_config
from groundnav.formats.errors import FileFormatError
from groundnav.formats.files import (
    MAX_MISSION_BYTES,
    MAX_NESTING,
    check_structure,
    read_bytes,
    read_text,
)
from groundnav.formats.mission_file import load_mission, save_mission
from groundnav.formats.params import ParamFileError, read_params, write_params
from groundnav.link.tlog import read_tlog
from groundnav.model.mission import Mission, planned_home, waypoint

MISSION = Mission(items=(waypoint(47.3981, 8.5459, 15.0),), planned_home=planned_home(47.3977, 8.5456, 488.0))
DEEP_JSON = "[" * 100_000 + "]" * 100_000
LONG_INT_PLAN = '{"fileType": "Plan", "version": 1' + "0" * 5000 + "}"


def crafted_plans(tmp_path):
    deep = tmp_path / "deep.plan"
    deep.write_text(DEEP_JSON)
    digits = tmp_path / "digits.plan"
    digits.write_text(LONG_INT_PLAN)
    zero = tmp_path / "zero.plan"
    zero.symlink_to("/dev/zero")
    return {"nested deeper than 64 levels": deep, "more than 100 digits": digits, "not a regular file": zero}


def test_crafted_plans_are_file_format_errors_naming_the_problem(tmp_path):
    for reason, path in crafted_plans(tmp_path).items():
        with pytest.raises(FileFormatError, match=reason) as caught:
            load_mission(path)
        assert str(path) in str(caught.value)


def test_cli_upload_of_crafted_plans_prints_one_line_not_a_traceback(capsys, tmp_path):
    for reason, path in crafted_plans(tmp_path).items():
        code = cli.main(["mission", "upload", str(path), "--connect", "udpout:127.0.0.1:9", "--no-log"])
        err = capsys.readouterr().err
        assert code == 1 and reason in err and "Traceback" not in err and "waiting for vehicle" not in err


def test_a_fifo_is_refused_without_waiting_for_a_writer(tmp_path):
    fifo = tmp_path / "pipe.plan"
    os.mkfifo(fifo)
    start = time.monotonic()
    with pytest.raises(FileFormatError, match=r"not a regular file \(a pipe\)"):
        load_mission(fifo)
    assert time.monotonic() - start < 1.0


def test_a_directory_stays_an_os_error(tmp_path):
    with pytest.raises(IsADirectoryError):
        read_text(tmp_path, 100)


def test_size_limit_is_read_from_the_file_not_trusted(tmp_path):
    big = tmp_path / "big.plan"
    with open(big, "wb") as f:  # sparse: costs no disk
        f.truncate(MAX_MISSION_BYTES + 1)
    with pytest.raises(FileFormatError, match="larger than the 8 MiB limit"):
        load_mission(big)
    small = tmp_path / "small"
    small.write_bytes(b"x" * 10)
    assert read_bytes(small, 10) == b"x" * 10
    with pytest.raises(FileFormatError, match="11 bytes"):
        small.write_bytes(b"x" * 11)
        read_bytes(small, 10)


def test_nesting_at_the_limit_parses_and_one_more_is_refused():
    check_structure("[" * MAX_NESTING + "]" * MAX_NESTING, "x", "json")
    with pytest.raises(FileFormatError, match="line 1|x:1"):
        check_structure("[" * (MAX_NESTING + 1), "x", "json")


def test_brackets_and_digits_inside_strings_do_not_count():
    check_structure('{"a": "' + "[" * 500 + "9" * 500 + '\\" ["}', "x", "json")
    check_structure("a = '" + "[" * 500 + "'\nb = \"\"\"" + "{" * 500 + '"""\n# ' + "[" * 500, "x", "toml")


def test_crafted_input_is_checked_in_linear_time():
    # Unterminated strings full of escaped quotes made a naive string pattern quadratic.
    start = time.monotonic()
    for text, syntax in (('"' + '\\"' * 500_000, "json"), ('"""' + "a" * 1_000_000, "toml"),
                         (("a." * 60 + "b = 1\n") * 8000, "toml")):
        check_structure(text, "x", syntax)
    assert time.monotonic() - start < 3.0


def test_waypoints_with_a_long_number_name_the_line(tmp_path):
    path = tmp_path / "long.waypoints"
    path.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t" + "4" * 5000 + "\t8\t488\t1\n")
    with pytest.raises(FileFormatError, match=r"long.waypoints:2: a number of more than 100 digits"):
        load_mission(path)


def test_params_file_limits(tmp_path):
    zero = tmp_path / "zero.params"
    zero.symlink_to("/dev/zero")
    with pytest.raises(ParamFileError, match="not a regular file"):
        read_params(zero)
    long = tmp_path / "long.params"
    long.write_text("MPC_XY_VEL_MAX " + "1" * 5000 + "\n")
    with pytest.raises(ParamFileError, match=":1: a number of more than 100 digits"):
        read_params(long)


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ("a = " + DEEP_JSON, "nested deeper than 64 levels"),
        ("a = " + "1" * 5000, "more than 100 digits"),
        ("a" + ".a" * 100_000 + " = 1", "dotted key of more than 64 levels"),  # minutes in tomllib
    ],
)
def test_config_toml_limits(tmp_path, text, reason):
    path = tmp_path / "groundnav.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=reason):
        load_config(path)


def test_tlog_read_refuses_a_device(tmp_path):
    zero = tmp_path / "zero.tlog"
    zero.symlink_to("/dev/zero")
    with pytest.raises(FileFormatError, match="not a regular file"):
        read_tlog(zero)


@pytest.mark.parametrize("name", ["m.plan", "m.waypoints"])
def test_saving_through_a_symlink_replaces_the_target_and_keeps_the_link(tmp_path, name):
    real_dir = tmp_path / "real"
    real_dir.mkdir()
    target = real_dir / name
    target.write_text("old")
    link = tmp_path / name
    link.symlink_to(target)
    save_mission(MISSION, link)
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert load_mission(target) == MISSION
    assert sorted(p.name for p in real_dir.iterdir()) == [name]  # temp file was beside the target
    assert sorted(p.name for p in tmp_path.iterdir()) == [name, "real"]


def test_params_save_through_a_symlink(tmp_path):
    target = tmp_path / "target.params"
    link = tmp_path / "link.params"
    link.symlink_to(target.name)  # relative, dangling until written
    write_params(link, [("MPC_XY_VEL_MAX", 12.0, False)])
    assert link.is_symlink() and [e.value for e in read_params(target)] == [12.0]
