"""The project's dialect: mavgen's output for mavlink_dialect/groundnav.xml, registered in common,
and the vehicle's COMPONENT_METADATA answer (the URI and CRC of the general metadata file, as PX4)."""

from __future__ import annotations

import json
import lzma
import zlib

from mavlink_dialect import groundnav_v20
from mavlink_dialect.generate import MODULE, generated_source
from tests.mavlink.harness import Harness, command_long, of_type
from vehicle_sim.mavlink.metadata import GENERAL_PATH, PARAMETERS_PATH, ftp_files
from vehicle_sim.mavlink.wire import MAVLINK_MSG_ID_COMPONENT_METADATA, Decoder, Encoder, mav


def test_committed_module_is_mavgens_output_for_the_xml():
    assert MODULE.read_text(encoding="utf-8") == generated_source(), "run: python mavlink_dialect/generate.py"


def test_component_metadata_has_mavlinks_id_layout_and_crc_extra():
    cls = groundnav_v20.MAVLink_component_metadata_message
    assert (cls.id, cls.msgname, cls.crc_extra) == (397, "COMPONENT_METADATA", 182)  # as PX4/MAVSDK/QGC
    assert cls.fieldnames == ["time_boot_ms", "file_crc", "uri"] and cls.unpacker.size == 108
    assert mav.mavlink_map[397] is cls  # the one common parser both sides use decodes it


def test_component_metadata_round_trips_on_the_wire():
    msg = groundnav_v20.MAVLink_component_metadata_message(1234, 0xDEADBEEF, b"mftp://etc/extras/x.json.xz")
    (back,) = Decoder().decode_datagram(Encoder(1, 1).pack(msg))
    assert back.get_type() == "COMPONENT_METADATA"
    assert (back.time_boot_ms, back.file_crc, back.uri) == (1234, 0xDEADBEEF, "mftp://etc/extras/x.json.xz")


def test_request_message_397_answers_with_the_general_files_uri_and_crc():
    h = Harness()
    h.advance(1.0)
    out = h.send(command_long(mav.MAV_CMD_REQUEST_MESSAGE, float(MAVLINK_MSG_ID_COMPONENT_METADATA)))
    (ack,) = of_type(out, "COMMAND_ACK")
    assert ack.result == mav.MAV_RESULT_ACCEPTED
    (meta,) = of_type(out, "COMPONENT_METADATA")
    assert meta.uri == "mftp://etc/extras/component_general.json.xz"  # PX4's form of mftp://[;comp=1]/etc/...
    files = ftp_files()
    assert meta.file_crc == zlib.crc32(files[GENERAL_PATH]) and 900 <= meta.time_boot_ms <= 1100
    general = json.loads(lzma.decompress(files[GENERAL_PATH]))
    (params,) = general["metadataTypes"]
    assert params["type"] == 1 and params["uri"] == "mftp://etc/extras/parameters.json.xz"
    assert params["fileCrc"] == zlib.crc32(files[PARAMETERS_PATH])
