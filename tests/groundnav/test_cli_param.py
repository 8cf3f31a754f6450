"""`groundnav param` against the real simulator (`vehicle-sim run`): metadata over FTP, the
range check before sending, the vehicle's refusal with its reason, the metadata cache."""

import json
import zlib
from pathlib import Path

import pytest

from groundnav import cli
from groundnav.formats.param_cache import vehicle_key
from groundnav.link import messages as mav
from groundnav.link.tlog import read_tlog
from tests.groundnav.test_cli_vehicle_sim import simulator
from vehicle_sim.autopilot.params import PARAMS
from vehicle_sim.mavlink.identity import UID, flight_sw_version
from vehicle_sim.mavlink.metadata import GENERAL_PATH, ftp_files, parameters_json

pytestmark = pytest.mark.e2e
#: The simulator's cache key: COMPONENT_METADATA announces the CRC32 of the general file as served.
KEY = vehicle_key(UID, flight_sw_version(), zlib.crc32(ftp_files()[GENERAL_PATH]))


@pytest.fixture(scope="module")
def sim_url():
    with simulator() as url:
        yield url


def run(capsys, tmp_path, *argv, log=False):
    extra = ["--log-dir", str(tmp_path / "logs")] if log else ["--no-log"]
    code = cli.main([*argv, "--cache-dir", str(tmp_path / "cache"), *extra])
    out, err = capsys.readouterr()
    return code, out, err


def sent_types(tmp_path: Path) -> set[str]:
    (path,) = (tmp_path / "logs").glob("*.tlog")
    parser = mav.Parser()
    types = set()
    for _, frame in read_tlog(path):
        types |= {m.get_type() for m in parser.feed(frame) if m.get_srcSystem() == 255}
    return types


def test_out_of_range_set_exits_2_naming_the_range_without_sending(capsys, tmp_path, sim_url):
    code, out, err = run(capsys, tmp_path, "param", "set", "NAV_ACC_RAD", "-1", "--connect", sim_url, log=True)
    assert code == 2, err
    assert "NAV_ACC_RAD: -1 is outside its range [0.05, 200] m: not sent" in err
    assert "PARAM_SET" not in sent_types(tmp_path) and "FILE_TRANSFER_PROTOCOL" in sent_types(tmp_path)


def test_get_json_has_exactly_the_issue_keys_from_the_vehicles_metadata(capsys, tmp_path, sim_url):
    code, out, err = run(capsys, tmp_path, "param", "get", "NAV_ACC_RAD", "--json", "--connect", sim_url)
    assert code == 0, err
    data = json.loads(out)
    assert list(data) == ["name", "value", "type", "default", "min", "max", "units", "description"]
    assert data == {"name": "NAV_ACC_RAD", "value": 3.0, "type": "REAL32", "default": 3.0, "min": 0.05,
                    "max": 200.0, "units": "m", "description": "default acceptance radius (paper: 3 m)"}
    # the second run takes the metadata from the cache, keyed by the vehicle's UID, firmware and metadata CRC
    assert (tmp_path / "cache" / f"{KEY}.parameters.json").is_file()
    code, out, err = run(capsys, tmp_path, "param", "get", "NAV_DLL_ACT", "--connect", sim_url)
    assert code == 0 and "from the cache" in err
    assert "(Return to launch)" in out and "[0..3]" in out
    # a REAL32 value is printed as the shortest decimal of its float32 (0.1, not 0.10000000149)
    code, out, err = run(capsys, tmp_path, "param", "get", "MPC_THR_MIN", "--json", "--connect", sim_url)
    assert code == 0 and json.loads(out)["value"] == 0.1
    code, out, err = run(capsys, tmp_path, "param", "get", "NO_SUCH_PARAM", "--connect", sim_url)
    assert code == 1 and "NO_SUCH_PARAM is not a parameter of vehicle 1" in err


def test_set_confirmed_then_list_with_a_glob(capsys, tmp_path, sim_url):
    code, out, err = run(capsys, tmp_path, "param", "set", "MPC_XY_CRUISE", "3.5", "--connect", sim_url)
    assert code == 0, err
    assert "confirmed" in out
    try:
        code, out, err = run(capsys, tmp_path, "param", "list", "MPC_XY_*", "--json", "--connect", sim_url)
        assert code == 0, err
        rows = {r["name"]: r for r in json.loads(out)}
        assert set(rows) == {p.name for p in PARAMS if p.name.startswith("MPC_XY_")}
        assert rows["MPC_XY_CRUISE"]["value"] == 3.5 and rows["MPC_XY_CRUISE"]["units"] == "m/s"
        assert "parameters 7" in err or f"parameters {len(PARAMS)}/{len(PARAMS)}" in err
    finally:
        run(capsys, tmp_path, "param", "set", "MPC_XY_CRUISE", "2", "--connect", sim_url)


def test_vehicle_refusal_exits_1_with_its_reason(capsys, tmp_path, sim_url):
    # A cached metadata entry that (wrongly) allows -1 lets the value through to the vehicle,
    # which refuses it and says why.
    doc = parameters_json()
    for entry in doc["parameters"]:
        if entry["name"] == "NAV_ACC_RAD":
            entry["min"] = -10.0
    cache = tmp_path / "cache"
    cache.mkdir()
    (cache / f"{KEY}.parameters.json").write_text(json.dumps(doc))
    code, out, err = run(capsys, tmp_path, "param", "set", "NAV_ACC_RAD", "-1", "--connect", sim_url)
    assert code == 1, err
    assert "refused: NAV_ACC_RAD: -1.0 outside [0.05, 200.0] m (vehicle kept 3)" in out


def test_save_parm(capsys, tmp_path, sim_url):
    path = tmp_path / "v.parm"
    code, out, err = run(capsys, tmp_path, "param", "save", str(path), "--connect", sim_url)
    assert code == 0, err
    lines = path.read_text().splitlines()
    assert len(lines) == len(PARAMS) and any(line.split() == ["SYS_AUTOSTART", "4001"] for line in lines)


def test_the_tui_session_fetches_every_parameter_with_its_metadata_on_connect(sim_url):
    import time

    from groundnav.config import load_config, with_overrides
    from groundnav.station import Station
    from groundnav.ui.live import LiveSession

    config = with_overrides(load_config(None), link={"url": sim_url}, log={"enabled": False})
    session = LiveSession(Station.open(config, log_name="test"))
    try:
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline:
            snap = session.snapshot()  # the first snapshot with a vehicle starts the fetch
            views = {p.name: p for p in snap.params}
            if len(views) == len(PARAMS) and all(v.description for v in views.values()):
                break
            time.sleep(0.1)
        assert set(views) == {p.name for p in PARAMS}
        for p in PARAMS:
            v = views[p.name]
            assert (v.min_value, v.max_value, v.units, v.description) == (p.min, p.max, p.unit, p.description)
        assert views["NAV_DLL_ACT"].values[2] == (2, "Return to launch")
    finally:
        session.close()
