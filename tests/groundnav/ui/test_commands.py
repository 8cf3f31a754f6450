"""The `:` command line's parser."""

import math

import pytest

from groundnav.ui.commands import CommandError, parse_command


@pytest.mark.parametrize(
    ("line", "action", "mode"),
    [
        ("mode auto", "set_mode", "MISSION"),
        ("mode hold", "set_mode", "HOLD"),
        ("mode loiter", "set_mode", "HOLD"),
        ("MODE RTL", "set_mode", "RTL"),
        ("rtl", "set_mode", "RTL"),
        ("land", "set_mode", "LAND"),
        ("auto", "set_mode", "MISSION"),
        ("arm", "arm", ""),
        ("arm throttle", "arm", ""),
        ("disarm", "disarm", ""),
        ("mission start", "mission_start", ""),
    ],
)
def test_motor_commands_parse_and_need_confirmation(line, action, mode):
    cmd = parse_command(line)
    assert cmd.action == action
    assert cmd.mode == mode
    assert cmd.moves_motors


def test_takeoff_takes_an_optional_altitude():
    assert math.isnan(parse_command("takeoff").value)
    assert parse_command("takeoff 12.5").value == 12.5
    with pytest.raises(CommandError, match="ALT_M must be > 0"):
        parse_command("takeoff -3")


def test_file_commands_keep_the_path_and_do_not_move_motors():
    cmd = parse_command("wp load 'my missions/loop.plan'")
    assert (cmd.action, cmd.path, cmd.moves_motors) == ("wp_load", "my missions/loop.plan", False)
    assert parse_command("wp save out.waypoints").path == "out.waypoints"
    assert parse_command("wp list").action == "wp_download"
    assert parse_command("wp write").action == "wp_upload"
    assert parse_command("wp set 3").moves_motors


def test_changealt_parses_a_range():
    cmd = parse_command("wp changealt 1 3 25")
    assert (cmd.first, cmd.last, cmd.value) == (1, 3, 25.0)
    with pytest.raises(CommandError, match="LAST"):
        parse_command("wp changealt 3 1 25")


def test_param_set_upper_cases_the_name_and_checks_the_value():
    cmd = parse_command("param set mpc_xy_vel_max 4")
    assert (cmd.action, cmd.name, cmd.value) == ("param_set", "MPC_XY_VEL_MAX", 4.0)
    with pytest.raises(CommandError, match="VALUE must be a number"):
        parse_command("param set X abc")
    with pytest.raises(CommandError, match="finite"):
        parse_command("param set X nan")


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ("", "empty command"),
        ("fly away", "unknown command 'fly'"),
        ("mode warp", "unknown flight mode 'warp'"),
        ("wp load", "usage: wp load FILE"),
        ("wp set -1", "whole number"),
        ("screen map", "unknown screen"),
        ("wp frobnicate", "unknown wp command"),
        ("param", "usage: param"),
        ('wp load "unterminated', "cannot split"),
    ],
)
def test_bad_command_lines_say_what_is_wrong(line, message):
    with pytest.raises(CommandError, match=message):
        parse_command(line)


def test_fence_and_rally_commands_parse_with_their_sizes_and_refuse_bad_ones():
    cmd = parse_command("fence circle 25 out")
    assert (cmd.action, cmd.name, cmd.mode, cmd.value) == ("fence_zone", "circle", "out", 25.0)
    assert parse_command("fence square 100").mode == "in"
    assert parse_command("rally add").action == "rally_add" and parse_command("rally clear").action == "rally_clear"
    for bad, fragment in (("fence circle 0", "> 0"), ("fence square 10 maybe", "in or out"), ("fence", "usage"),
                          ("rally add high", "ALT_M")):  # fmt: skip
        with pytest.raises(CommandError, match=fragment):
            parse_command(bad)


def test_fence_and_rally_edit_commands_parse_with_their_reference_and_numbers():
    move = parse_command("fence move p1.2 47.5 8.25")
    assert (move.action, move.mode, move.name, move.value, move.value2) == ("fence_edit", "move", "P1.2", 47.5, 8.25)
    assert move.text == "fence move P1.2 47.5 8.25"
    assert parse_command("fence radius C1 40").value == 40.0
    assert parse_command("fence out P2").mode == "out"
    assert parse_command("rally alt R1 25").action == "rally_edit"
    assert parse_command("rally delete R3").name == "R3"


@pytest.mark.parametrize(("line", "match"), [("fence move P1.2 47.5", "usage: fence move REF LAT LON"),
                                             ("fence radius C1 wide", "RADIUS_M must be a number"),
                                             ("rally alt R1", "usage: rally alt REF ALT_M"),
                                             ("fence spin P1", "usage: fence circle")])
def test_bad_fence_edit_commands_say_what_is_wrong(line, match):
    with pytest.raises(CommandError, match=match):
        parse_command(line)
