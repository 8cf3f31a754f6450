"""Parameter metadata in PX4's JSON schema: parse it, and check a value against it.

PX4 (and vehicle-sim) serve ``parameters.json.xz`` over MAVLink FTP; each entry names
a parameter's type, default, range, units, short/long description, decimal places,
enum values and bitmask bits. Everything read from the vehicle is bounded: the
decompressed document by `MAX_JSON_BYTES`, its entries by `MAX_PARAMS`, and a
malformed entry is skipped, never trusted.
"""

from __future__ import annotations

import json
import lzma
import math
from dataclasses import dataclass

#: Largest decompressed metadata accepted (PX4's full table is about 1 MB).
MAX_JSON_BYTES = 8 << 20
MAX_PARAMS = 10_000
INT32_MIN, INT32_MAX = -(2**31), 2**31 - 1


class MetadataError(ValueError):
    """The metadata could not be read; the message says why."""


@dataclass(frozen=True)
class ParamMeta:
    """What the vehicle says about one parameter (NaN / "" where it says nothing)."""

    name: str
    type: str = ""
    default: float = math.nan
    min: float = math.nan
    max: float = math.nan
    units: str = ""
    description: str = ""
    long_description: str = ""
    decimals: int | None = None
    values: tuple[tuple[int, str], ...] = ()
    bitmask: tuple[tuple[int, str], ...] = ()
    reboot_required: bool = False

    @property
    def is_int(self) -> bool:
        """An integer parameter (Int32 and friends)."""
        return self.type.lower().startswith(("int", "uint"))

    def range_text(self) -> str:
        """``"0.05..200 m"``, or "" when no range is known."""
        if math.isnan(self.min) and math.isnan(self.max):
            return ""
        low = "" if math.isnan(self.min) else f"{self.min:g}"
        high = "" if math.isnan(self.max) else f"{self.max:g}"
        return f"{low}..{high}" + (f" {self.units}" if self.units else "")

    def value_name(self, value: float) -> str:
        """The enum meaning of `value`, or ""."""
        return dict(self.values).get(int(value), "") if value == int(value) else ""

    def check(self, value: float) -> str:
        """Why `value` must not be sent, naming the range; "" when it may."""
        if not math.isfinite(value):
            return f"{self.name}: value must be finite"
        if self.is_int and (value != int(value) or not INT32_MIN <= value <= INT32_MAX):
            return f"{self.name} is an integer parameter: {value:g} is not a 32-bit integer"
        low = -math.inf if math.isnan(self.min) else self.min
        high = math.inf if math.isnan(self.max) else self.max
        if not low <= value <= high:
            units = f" {self.units}" if self.units else ""
            return f"{self.name}: {value:g} is outside its range [{self.min:g}, {self.max:g}]{units}"
        return ""


def _number(entry: dict, key: str) -> float:
    value = entry.get(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return math.nan
    return float(value)


def _pairs(items: object, key: str) -> tuple[tuple[int, str], ...]:
    if not isinstance(items, list):
        return ()
    out = []
    for item in items[:64]:
        if isinstance(item, dict) and isinstance(item.get(key), int) and isinstance(item.get("description"), str):
            out.append((int(item[key]), item["description"]))
    return tuple(out)


def _entry(raw: object) -> ParamMeta | None:
    if not isinstance(raw, dict) or not isinstance(raw.get("name"), str) or not 0 < len(raw["name"]) <= 16:
        return None
    text = {k: raw.get(k) if isinstance(raw.get(k), str) else "" for k in ("type", "units", "shortDesc", "longDesc")}
    decimals = raw.get("decimalPlaces")
    return ParamMeta(
        name=raw["name"], type=text["type"], default=_number(raw, "default"), min=_number(raw, "min"),
        max=_number(raw, "max"), units=text["units"], description=text["shortDesc"],
        long_description=text["longDesc"],
        decimals=decimals if isinstance(decimals, int) and 0 <= decimals <= 12 else None,
        values=_pairs(raw.get("values"), "value"), bitmask=_pairs(raw.get("bitmask"), "index"),
        reboot_required=raw.get("rebootRequired") is True,
    )  # fmt: skip


def parse_metadata(data: bytes) -> dict[str, ParamMeta]:
    """Parameter name -> metadata from an xz-compressed (or plain) ``parameters.json``.

    Raises:
        MetadataError: not xz/JSON, larger than `MAX_JSON_BYTES`, or no parameter list.
    """
    text = decompress(data) if data[:6] == b"\xfd7zXZ\x00" else data
    try:
        doc = json.loads(text)
    except (UnicodeDecodeError, ValueError) as exc:
        raise MetadataError(f"parameter metadata is not JSON: {exc}") from None
    params = doc.get("parameters") if isinstance(doc, dict) else None
    if not isinstance(params, list):
        raise MetadataError("parameter metadata has no 'parameters' list")
    out: dict[str, ParamMeta] = {}
    for raw in params[:MAX_PARAMS]:
        meta = _entry(raw)
        if meta is not None:
            out[meta.name] = meta
    return out


def decompress(data: bytes) -> bytes:
    """Decompress xz data, refusing more than `MAX_JSON_BYTES`.

    Raises:
        MetadataError: corrupt, truncated or too large.
    """
    decoder = lzma.LZMADecompressor(format=lzma.FORMAT_XZ)
    try:
        out = decoder.decompress(data, max_length=MAX_JSON_BYTES + 1)
    except lzma.LZMAError as exc:
        raise MetadataError(f"metadata is not valid xz: {exc}") from None
    if len(out) > MAX_JSON_BYTES:
        raise MetadataError(f"metadata decompresses to more than {MAX_JSON_BYTES} bytes")
    if not decoder.eof:
        raise MetadataError("metadata xz stream is truncated")
    return out


#: Longest FTP path taken from a URI (the wire field is 100 characters).
_MAX_PATH_CHARS = 200


def mftp_path(uri: str, component: int = 1) -> str | None:
    """The FTP path of an ``mftp://`` URI on ``component``, or None.

    MAVLink writes ``mftp://[;comp=N]/path``; PX4 writes ``mftp://etc/extras/...``
    (no selector, the path relative to the root). A selector naming another
    component, a non-mftp scheme or a path with ``..`` gives None.
    """
    if not isinstance(uri, str) or not uri.startswith("mftp://"):
        return None
    rest = uri[len("mftp://"):]
    if rest.startswith("[;comp="):
        selector, sep, rest = rest[len("[;comp="):].partition("]")
        if not sep or not selector.isdigit() or int(selector) != component:
            return None
    path = "/" + rest.lstrip("/")
    if len(path) > _MAX_PATH_CHARS or ".." in path.split("/") or "[" in path or "\x00" in path:
        return None
    return path


def parameter_uri(general: bytes, component: int = 1) -> str | None:
    """The FTP path of the parameter metadata named by ``component_general.json(.xz)``.

    Returns the path for an ``mftp://`` URI of type 1 (COMP_METADATA_TYPE_PARAMETER)
    on ``component``, else None (the caller then tries PX4's conventional path).
    """
    try:
        doc = json.loads(decompress(general) if general[:6] == b"\xfd7zXZ\x00" else general)
    except (MetadataError, UnicodeDecodeError, ValueError):
        return None
    types = doc.get("metadataTypes") if isinstance(doc, dict) else None
    for item in types if isinstance(types, list) else []:
        if isinstance(item, dict) and item.get("type") == 1:
            path = mftp_path(item.get("uri"), component)
            if path is not None:
                return path
    return None
    types = doc.get("metadataTypes") if isinstance(doc, dict) else None
    for item in types if isinstance(types, list) else []:
        uri = item.get("uri") if isinstance(item, dict) else None
        if item.get("type") == 1 and isinstance(uri, str) and uri.startswith("mftp://"):
            path = "/" + uri[len("mftp://"):].lstrip("/")
            if "[" not in path and len(path) < 200:  # PX4's [;comp=N] selector is not ours to follow
                return path
    return None

