"""Which reader a log needs, decided by its first bytes, never by its extension."""

from __future__ import annotations

from pathlib import Path

from vehicle_sim.files import MAX_LOG_BYTES, UnreadableFile, read_bytes
from vehicle_sim.replay.logdata import LogData, LogReadError

ULOG_MAGIC = b"ULog\x01\x12\x35"
DATAFLASH_MAGIC = b"\xa3\x95"
_MAVLINK_STX = (0xFE, 0xFD)
_TLOG_TIMESTAMP_BYTES = 8


def detect_format(path: str | Path) -> str:
    """Name the log format from the file's magic bytes.

    Args:
        path: any file.

    Returns:
        ``"ulog"`` or ``"dataflash"``.

    Raises:
        LogReadError: the file is missing, empty or of another kind; the
            message says what it looks like.
    """
    path = Path(path)
    try:
        head = read_bytes(path, MAX_LOG_BYTES, head_bytes=64)
    except UnreadableFile as exc:
        raise LogReadError(str(exc)) from None
    except FileNotFoundError:
        raise LogReadError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise LogReadError(f"{path}: is a directory, not a log file") from None
    except OSError as exc:
        raise LogReadError(f"{path}: cannot read the file ({exc.strerror})") from None
    if not head:
        raise LogReadError(f"{path.name}: the file is empty")
    if head.startswith(ULOG_MAGIC):
        return "ulog"
    if head.startswith(DATAFLASH_MAGIC):
        return "dataflash"
    if head.startswith(ULOG_MAGIC[:4]):
        raise LogReadError(f"{path.name}: starts with 'ULog' but its header is damaged")
    if head.startswith(b"FMT,") or head.lstrip().startswith(b"FMT,"):
        raise LogReadError(
            f"{path.name}: a text DataFlash log; replay reads the binary log (.bin) it was made from"
        )
    if len(head) > _TLOG_TIMESTAMP_BYTES and head[_TLOG_TIMESTAMP_BYTES] in _MAVLINK_STX:
        raise LogReadError(
            f"{path.name}: looks like a MAVLink telemetry log (.tlog); replay needs the"
            " onboard log (PX4 .ulg or ArduPilot .bin)"
        )
    raise LogReadError(
        f"{path.name}: not a PX4 ULog (magic 'ULog') or ArduPilot DataFlash log (magic 0xA3 0x95);"
        f" it starts with {head[:8].hex(' ')}"
    )


def read_log(path: str | Path, gps_delay_ms: float | None = None) -> LogData:
    """Read a PX4 ULog or ArduPilot DataFlash log, whatever its extension.

    Args:
        path: the log file.
        gps_delay_ms: GPS latency override; None uses the log's parameter.

    Returns:
        The log converted to the estimator's sample types.

    Raises:
        LogReadError: unreadable, truncated before any data, or no IMU data.
    """
    if detect_format(path) == "ulog":
        from vehicle_sim.replay.ulog import read_ulog

        return read_ulog(path, gps_delay_ms)
    from vehicle_sim.replay.dataflash import read_dataflash

    return read_dataflash(path, gps_delay_ms)
