"""Format detection by magic bytes, whatever the extension, and clear errors for the rest."""

from __future__ import annotations

import numpy as np

import pytest

from tests.replay.dataflash_writer import DataFlashWriter
from tests.replay.test_ulog import write_imu
from tests.replay.ulog_writer import ULogWriter
from vehicle_sim.replay.formats import detect_format, read_log
from vehicle_sim.replay.logdata import LogReadError


def ulog_bytes() -> bytes:
    w = ULogWriter(1_000_000)
    write_imu(w, n=20)
    return w.to_bytes()


def dataflash_bytes() -> bytes:
    w = DataFlashWriter()
    w.define("IMU", "Qffffff", "TimeUS,GyrX,GyrY,GyrZ,AccX,AccY,AccZ")
    for i in range(20):
        w.write("IMU", TimeUS=1_000_000 + 2500 * i, AccZ=-9.8)
    return w.to_bytes()


@pytest.mark.parametrize("name", ["a.ulg", "a.ULG", "a.bin", "a.BIN", "a.log", "noext"])
def test_ulog_is_detected_by_magic_whatever_the_extension(tmp_path, name):
    path = tmp_path / name
    path.write_bytes(ulog_bytes())
    assert detect_format(path) == "ulog"
    assert read_log(path).log_format == "ulog"


@pytest.mark.parametrize("name", ["a.bin", "a.BIN", "a.ulg", "a.dat"])
def test_dataflash_is_detected_by_magic_whatever_the_extension(tmp_path, name):
    path = tmp_path / name
    path.write_bytes(dataflash_bytes())
    assert detect_format(path) == "dataflash"
    assert read_log(path).log_format == "dataflash"


@pytest.mark.parametrize("content, message", [
    (b"", "empty"),
    (b"FMT, 128, 89, FMT, BBnNZ, Type,Length,Name,Format,Columns\n", "text DataFlash log"),
    (b"\x00\x05\xc1\x2b\x3c\x4d\x5e\x6f\xfe\x09\x00\x01\x01" + bytes(20), "telemetry log"),
    (b"ULog\x00\x00\x00\x01" + bytes(8), "header is damaged"),
    (b"PK\x03\x04 a zip file" + bytes(40), r"not a PX4 ULog .* it starts with 50 4b 03 04"),
])
def test_files_of_other_kinds_say_what_they_look_like(tmp_path, content, message):
    path = tmp_path / "x.bin"
    path.write_bytes(content)
    with pytest.raises(LogReadError, match=message):
        read_log(path)


def test_missing_file_and_directory_are_clear_errors(tmp_path):
    with pytest.raises(LogReadError, match="no such file"):
        read_log(tmp_path / "nope.ulg")
    with pytest.raises(LogReadError, match="is a directory"):
        read_log(tmp_path)


def test_dataflash_magic_followed_by_garbage_is_a_clear_error(tmp_path):
    path = tmp_path / "junk.bin"
    path.write_bytes(b"\xa3\x95" + np.random.default_rng(0).bytes(4000))
    with pytest.raises(LogReadError):
        read_log(path)


def test_ulog_header_followed_by_garbage_is_a_clear_error(tmp_path):
    path = tmp_path / "junk.ulg"
    path.write_bytes(ulog_bytes()[:16] + bytes(range(256)) * 8)
    with pytest.raises(LogReadError):
        read_log(path)


def test_gps_delay_override_must_be_a_sane_number(tmp_path):
    path = tmp_path / "a.ulg"
    path.write_bytes(ulog_bytes())
    with pytest.raises(LogReadError, match="--gps-delay-ms"):
        read_log(path, gps_delay_ms=-5.0)
