from dataclasses import replace

from tests.mavlink.harness import API, GCS, Harness, command_long, of_type
from vehicle_sim.mavlink.heartbeat import build_heartbeat
from vehicle_sim.mavlink.px4_modes import Px4Mode
from vehicle_sim.mavlink.wire import Decoder, mav


def test_heartbeat_is_mavlink2_px4_quadrotor_from_component_1():
    h = Harness()
    h.advance(0.1)
    link, data = h.raw[0]
    assert data[0] == 0xFD  # MAVLink 2 magic
    beats = of_type(Decoder().decode_datagram(data), "HEARTBEAT")
    assert beats, "the first frame is the heartbeat"
    hb = beats[0]
    assert (hb.get_srcSystem(), hb.get_srcComponent()) == (1, 1)
    assert hb.type == mav.MAV_TYPE_QUADROTOR
    assert hb.autopilot == mav.MAV_AUTOPILOT_PX4
    assert hb.custom_mode == 0x03040000  # AUTO.LOITER
    assert hb.system_status == mav.MAV_STATE_STANDBY
    assert hb.base_mode & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED


def test_heartbeat_goes_out_at_1hz_on_every_link_not_every_tick():
    h = Harness()
    api = of_type(h.advance(5.0, link=None), "HEARTBEAT")
    per_link = {0: 0, 1: 0}
    for link, data in h.raw:
        if of_type(Decoder().decode_datagram(data), "HEARTBEAT"):
            per_link[link] += 1
    assert len(api) == 10
    assert per_link == {API: 5, GCS: 5}


def test_heartbeat_follows_arming_within_a_tenth_of_a_second():
    h = Harness()
    h.advance(0.5)
    h.send(command_long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1.0))
    beats = of_type(h.advance(0.12), "HEARTBEAT")
    assert beats and beats[0].base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
    assert beats[0].system_status == mav.MAV_STATE_ACTIVE


def test_booting_vehicle_reports_mav_state_boot():
    snap = replace(Harness().vehicle.snapshot(), booting=True)
    assert build_heartbeat(snap).system_status == mav.MAV_STATE_BOOT


def test_gcs_silence_counts_from_the_last_ground_station_heartbeat():
    h = Harness()
    h.advance(1.0)
    assert h.vehicle.gcs_silence_s is None
    h.send(mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3), GCS)
    h.advance(2.0)
    assert 1.9 < h.vehicle.gcs_silence_s < 2.1
    # A heartbeat on the API link (MAVSDK's) counts the same.
    h.send(mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3), API)
    h.advance(0.5)
    assert h.vehicle.gcs_silence_s < 0.6


def test_mode_change_shows_in_the_next_heartbeat():
    h = Harness()
    h.send(command_long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1.0))
    h.advance(1.0)
    h.send(command_long(mav.MAV_CMD_DO_SET_MODE, 1.0, 4.0, 6.0))
    beats = of_type(h.advance(0.15), "HEARTBEAT")
    assert beats[-1].custom_mode == Px4Mode.AUTO_LAND.custom_mode
