import math

import numpy as np
import pytest

from vehicle_sim.autopilot.flight_computer import gains_from_params, nav_config_from_params
from vehicle_sim.autopilot.params import PARAMS, ParamStore, ParamType, parse_param_text

REQUIRED_PX4 = {
    "MIS_TAKEOFF_ALT": (ParamType.REAL32, 5.0),
    "NAV_ACC_RAD": (ParamType.REAL32, 3.0),
    "RTL_RETURN_ALT": (ParamType.REAL32, None),
    "MPC_XY_CRUISE": (ParamType.REAL32, None),
    "COM_DL_LOSS_T": (ParamType.INT32, None),
    "NAV_DLL_ACT": (ParamType.INT32, None),
    "COM_DISARM_LAND": (ParamType.REAL32, None),
    "COM_POS_FS_DELAY": (ParamType.INT32, None),
    "COM_LOW_BAT_ACT": (ParamType.INT32, None),
    "EKF2_GPS_DELAY": (ParamType.REAL32, None),
}


def test_px4_parameters_exist_with_px4_types_and_paper_defaults():
    store = ParamStore()
    for name, (ptype, default) in REQUIRED_PX4.items():
        assert ParamStore.spec(name).type == ptype
        if default is not None:
            assert store[name] == default


def test_table_rows_are_consistent():
    names = [p.name for p in PARAMS]
    assert len(names) == len(set(names))
    for p in PARAMS:
        assert len(p.name) <= 16 and p.name.isupper()
        assert p.min <= p.default <= p.max
        assert p.description
        if p.type == ParamType.INT32:
            assert float(p.default).is_integer()


def test_estimator_tuning_has_its_own_prefix_and_reaches_the_nav_config():
    store = ParamStore({"CDKF_BARO_NOISE": 0.7})
    cfg = nav_config_from_params(store)
    assert cfg.baro_noise_m == pytest.approx(0.7)
    assert any(p.name.startswith("CDKF_") for p in PARAMS)


def test_set_refuses_out_of_range_and_keeps_the_old_value():
    store = ParamStore()
    result = store.set("NAV_ACC_RAD", -1.0)
    assert not result.ok and "outside" in result.reason
    assert store["NAV_ACC_RAD"] == 3.0


def test_set_refuses_unknown_names_non_integers_and_nan():
    store = ParamStore()
    assert not store.set("NO_SUCH_PARAM", 1.0).ok
    assert not store.set("COM_DL_LOSS_T", 2.5).ok
    assert not store.set("MIS_TAKEOFF_ALT", math.nan).ok


def test_real32_values_are_stored_as_float32_so_the_echo_matches():
    store = ParamStore()
    result = store.set("MIS_TAKEOFF_ALT", 7.1)
    assert result.ok and result.value == float(np.float32(7.1))


def test_version_rises_only_on_change():
    store = ParamStore()
    v0 = store.version
    store.set("MPC_XY_CRUISE", store["MPC_XY_CRUISE"])
    assert store.version == v0
    store.set("MPC_XY_CRUISE", 3.0)
    assert store.version == v0 + 1


def test_gains_follow_parameters():
    store = ParamStore({"MPC_XY_P": 0.5, "MPC_TILTMAX_AIR": 20.0})
    g = gains_from_params(store)
    assert g.pos_p_xy == 0.5
    assert g.tilt_max_rad == pytest.approx(math.radians(20.0))


def test_param_file_reads_qgc_and_plain_formats():
    text = "# comment\n1\t1\tNAV_ACC_RAD\t2.5\t9\nMIS_TAKEOFF_ALT 8\nCOM_DL_LOSS_T,20\n"
    assert parse_param_text(text) == {"NAV_ACC_RAD": 2.5, "MIS_TAKEOFF_ALT": 8.0, "COM_DL_LOSS_T": 20.0}
    store = ParamStore()
    assert store.load_text(text + "NAV_ACC_RAD 999\n") == [
        "NAV_ACC_RAD: 999.0 outside [0.05, 200.0] m"
    ]
    assert store["MIS_TAKEOFF_ALT"] == 8.0


def test_param_file_with_a_bad_line_names_the_line():
    with pytest.raises(ValueError, match="line 2"):
        parse_param_text("NAV_ACC_RAD 3\nthis is not a parameter line at all\n")


def test_bad_override_raises_with_the_reason():
    with pytest.raises(ValueError, match="MIS_TAKEOFF_ALT"):
        ParamStore({"MIS_TAKEOFF_ALT": 1000.0})


@pytest.mark.parametrize("param", PARAMS, ids=lambda p: p.name)
def test_every_documented_limit_is_accepted_also_as_float32_from_the_wire(param):
    store = ParamStore()
    for limit in (param.min, param.max):
        assert store.set(param.name, limit).ok, (param.name, limit)
        # PARAM_SET carries a float32: the limit as it arrives must pass too.
        assert store.set(param.name, float(np.float32(limit))).ok, (param.name, limit)


def test_a_value_just_beyond_a_limit_in_float32_is_still_refused():
    store = ParamStore()
    above = float(np.nextafter(np.float32(0.1), np.float32(1.0)))
    result = store.set("BAT_EMERGEN_THR", above)
    assert not result.ok and "outside" in result.reason
    assert store["BAT_EMERGEN_THR"] == pytest.approx(0.05)


def test_a_params_file_may_set_a_documented_limit(tmp_path):
    path = tmp_path / "limits.params"
    path.write_text("BAT_EMERGEN_THR 0.1\nMPC_TKO_SPEED,0.2\n")
    store = ParamStore()
    assert store.load_file(path) == []
    assert store["BAT_EMERGEN_THR"] == pytest.approx(0.1)
