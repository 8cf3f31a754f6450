from vehicle_sim.autopilot.status import FlightMode, Px4Mode


def test_modes_carry_px4_main_and_sub_modes():
    assert FlightMode.MISSION.custom_mode == 0x04040000
    assert FlightMode.RTL.custom_mode == 84148224
    assert FlightMode.from_px4(4, 3) == FlightMode.HOLD
    assert FlightMode.from_px4(4, 0) == FlightMode.MISSION
    assert FlightMode.from_px4(3, 0) is None


def test_px4_numbers_decode_auto_sub_zero_as_mission_and_posctl_slow_as_posctl():
    assert Px4Mode.from_numbers(4, 0) is Px4Mode.AUTO_MISSION
    assert Px4Mode.from_numbers(3, 2) is Px4Mode.POSCTL
    assert Px4Mode.from_numbers(4, 9) is None
    assert FlightMode.from_px4(3, 2) is None


def test_every_flight_mode_is_a_px4_auto_mode_with_the_same_custom_mode():
    for mode in FlightMode:
        px4 = Px4Mode(mode.value)
        assert px4.name.startswith("AUTO_") and px4.custom_mode == mode.custom_mode
