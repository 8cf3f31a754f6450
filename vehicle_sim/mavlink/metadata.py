"""The vehicle's parameter metadata in PX4's JSON schema, and the files FTP serves.

PX4 publishes `parameters.json` (name, type, default, min, max, units, short and
long description, decimal places, enum values, bitmask bits, group) compressed with xz under `/etc/extras/`, listed by a
`component_general.json` that names each metadata file by an `mftp://` URI;
QGroundControl and groundnav read ranges, units and descriptions from it. Both
are derived from the one parameter table (`vehicle_sim/autopilot/params.py`),
so the table stays the single source of truth. A client finds the general file
without knowing its path: MAV_CMD_REQUEST_MESSAGE(COMPONENT_METADATA) answers with
its `mftp://` URI and CRC32, as PX4 does.
"""

from __future__ import annotations

import json
import lzma
import zlib
from collections.abc import Iterable

from vehicle_sim import __version__
from vehicle_sim.autopilot.params import PARAMS, Param, ParamType
from vehicle_sim.mavlink.wire import MAVLink_component_metadata_message, Message

EXTRAS_DIR = "/etc/extras"
PARAMETERS_PATH = f"{EXTRAS_DIR}/parameters.json.xz"
GENERAL_PATH = f"{EXTRAS_DIR}/component_general.json.xz"
#: COMP_METADATA_TYPE_PARAMETER (MAVLink's COMP_METADATA_TYPE enum).
METADATA_TYPE_PARAMETER = 1


def mftp_uri(path: str) -> str:
    """The `mftp://` URI of a file on this component, as PX4 writes them (no `[;comp=N]`)."""
    return "mftp://" + path.lstrip("/")


def parameter_entry(p: Param) -> dict[str, object]:
    """One parameter in PX4's parameter-metadata schema."""
    is_int = p.type == ParamType.INT32
    cast = int if is_int else float
    entry: dict[str, object] = {
        "name": p.name,
        "type": "Int32" if is_int else "Float",
        "default": cast(p.default),
        "min": cast(p.min),
        "max": cast(p.max),
        "shortDesc": p.description,
        "group": p.name.split("_", 1)[0],
    }
    if p.unit:
        entry["units"] = p.unit
    if p.long_description:
        entry["longDesc"] = p.long_description
    if not is_int:
        entry["decimalPlaces"] = p.decimals
    if p.values:
        entry["values"] = [{"value": v, "description": d} for v, d in p.values]
    if p.bitmask:
        entry["bitmask"] = [{"index": i, "description": d} for i, d in p.bitmask]
    return entry


def parameters_json(params: Iterable[Param] = PARAMS) -> dict[str, object]:
    """The whole parameter-metadata document."""
    return {"version": 1, "scope": "Firmware", "parameters": [parameter_entry(p) for p in params]}


def component_general_json(parameters_xz: bytes) -> dict[str, object]:
    """The general metadata document that points at the parameter metadata (its CRC32 for caching)."""
    return {
        "version": 1,
        "vendorName": "groundnav",
        "modelName": "vehicle-sim",
        "firmwareVersion": __version__,
        "metadataTypes": [
            {"type": METADATA_TYPE_PARAMETER, "uri": mftp_uri(PARAMETERS_PATH), "fileCrc": zlib.crc32(parameters_xz)}
        ],
    }


def _xz(doc: dict[str, object]) -> bytes:
    return lzma.compress(json.dumps(doc, separators=(",", ":")).encode(), format=lzma.FORMAT_XZ)


def ftp_files() -> dict[str, bytes]:
    """The tree the vehicle's FTP server serves: path -> contents."""
    parameters = _xz(parameters_json())
    return {GENERAL_PATH: _xz(component_general_json(parameters)), PARAMETERS_PATH: parameters}


def build_component_metadata(files: dict[str, bytes], time_boot_ms: int) -> Message:
    """COMPONENT_METADATA, as PX4 answers MAV_CMD_REQUEST_MESSAGE(397): the general file's
    `mftp://` URI and the CRC32 of the file as served (clients cache by it)."""
    uri = mftp_uri(GENERAL_PATH).encode("ascii")
    return MAVLink_component_metadata_message(time_boot_ms & 0xFFFFFFFF, zlib.crc32(files[GENERAL_PATH]), uri)
