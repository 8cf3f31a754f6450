from vehicle_sim.autopilot.status import FlightMode


def test_modes_carry_px4_main_and_sub_modes():
    assert FlightMode.MISSION.custom_mode == 0x04040000
    assert FlightMode.RTL.custom_mode == 84148224
    assert FlightMode.from_px4(4, 3) == FlightMode.HOLD
    assert FlightMode.from_px4(4, 0) == FlightMode.MISSION
    assert FlightMode.from_px4(3, 0) is None
