"""The vehicle's system id is an argument (``vehicle-sim run --sysid N``), not a constant (issue 17)."""

from __future__ import annotations

import argparse

import pytest

from tests.mavlink.harness import Harness, command_long, of_type
from vehicle_sim.mavlink.wire import Encoder, mav
from vehicle_sim.run import _system_id, add_parser


def test_system_2_speaks_as_2_answers_requests_for_2_and_ignores_those_for_1():
    h = Harness(system_id=2)
    beats = of_type(h.advance(1.5), "HEARTBEAT")
    assert beats and {m.get_srcSystem() for m in beats} == {2}
    (ack,) = of_type(h.send(command_long(mav.MAV_CMD_REQUEST_MESSAGE, 148.0, target=(2, 1))), "COMMAND_ACK")
    assert ack.result == mav.MAV_RESULT_ACCEPTED and ack.get_srcSystem() == 2
    assert h.send(command_long(mav.MAV_CMD_REQUEST_MESSAGE, 148.0, target=(1, 1))) == []
    assert h.endpoint.stats.wrong_target == 1
    (count,) = of_type(h.send(mav.MAVLink_mission_request_list_message(2, 1, 0)), "MISSION_COUNT")
    assert count.count == 0 and count.get_srcSystem() == 2


def test_the_other_vehicles_own_id_is_not_an_echo_but_ours_is():
    h = Harness(system_id=2)
    for sysid, echo in ((1, 0), (2, 1)):
        frame = Encoder(sysid, 1).pack(mav.MAVLink_heartbeat_message(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4, 0, 0, 0, 3))
        h.send_bytes(frame)
        assert h.endpoint.stats.own_echo == echo


def _args(*argv: str):
    parser = argparse.ArgumentParser()
    add_parser(parser.add_subparsers())
    return parser.parse_args(["run", *argv])


def test_sysid_flag_else_the_params_files_mav_sys_id_else_1(tmp_path):
    assert _system_id(_args("--sysid", "7")) == 7
    params = tmp_path / "v.params"
    params.write_text("MAV_SYS_ID 3\n")
    assert _system_id(_args("--params", str(params))) == 3
    assert _system_id(_args("--params", str(params), "--sysid", "2")) == 2
    assert _system_id(_args()) == 1


def test_a_bad_sysid_is_refused_naming_the_range(capsys):
    for bad in ("0", "251", "two"):
        with pytest.raises(SystemExit):
            _args("--sysid", bad)
        assert "expected a MAVLink system id 1..250" in capsys.readouterr().err
