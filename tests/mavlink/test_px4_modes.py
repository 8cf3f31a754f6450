import math

import pytest

from vehicle_sim.mavlink.px4_modes import Px4Mode, base_mode, mode_from_set_mode


@pytest.mark.parametrize(
    "mode, custom",
    [
        (Px4Mode.MANUAL, 65536),
        (Px4Mode.POSCTL, 196608),
        (Px4Mode.AUTO_TAKEOFF, 33816576),
        (Px4Mode.AUTO_LOITER, 50593792),
        (Px4Mode.AUTO_MISSION, 67371008),
        (Px4Mode.AUTO_RTL, 84148224),
        (Px4Mode.AUTO_LAND, 100925440),
        (Px4Mode.OFFBOARD, 393216),
    ],
)
def test_custom_mode_packs_main_and_sub_like_px4(mode, custom):
    assert mode.custom_mode == custom


def test_base_mode_matches_px4_typical_values():
    assert base_mode(Px4Mode.AUTO_MISSION, armed=False) == 29
    assert base_mode(Px4Mode.AUTO_MISSION, armed=True) == 157
    assert base_mode(Px4Mode.POSCTL, armed=True) == 209
    assert base_mode(Px4Mode.OFFBOARD, armed=False) == 9


def test_do_set_mode_decodes_mavsdk_and_mavproxy_forms():
    assert mode_from_set_mode(1.0, 4.0, 4.0) is Px4Mode.AUTO_MISSION  # MAVSDK start_mission
    assert mode_from_set_mode(129.0, 4.0, 3.0) is Px4Mode.AUTO_LOITER  # armed base mode
    assert mode_from_set_mode(1.0, 4.0, 0.0) is Px4Mode.AUTO_MISSION  # AUTO sub 0
    assert mode_from_set_mode(4.0, math.nan, math.nan) is Px4Mode.AUTO_MISSION  # MAVProxy `mode 4`


def test_do_set_mode_with_nan_or_unknown_numbers_names_no_mode():
    assert mode_from_set_mode(math.nan, 4.0, 4.0) is None
    assert mode_from_set_mode(1.0, math.nan, 4.0) is None
    assert mode_from_set_mode(1.0, 4.0, 7.0) is None  # reserved sub-mode
    assert mode_from_set_mode(1.0, 1e30, 0.0) is None
    assert Px4Mode.from_numbers(0, 0) is None
