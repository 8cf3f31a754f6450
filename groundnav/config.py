"""The ground station's configuration: frozen dataclasses with defaults, one loader.

`load_config` reads an optional TOML file whose tables mirror the dataclasses
(``[link]``, ``[log]``, ``[command]``, ``[health]``, ``[telemetry]``) and
validates every value once; the rest of the program receives a `Config`.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from groundnav.formats.errors import FileFormatError
from groundnav.formats.files import MAX_SETTINGS_BYTES, check_structure, read_text


class ConfigError(ValueError):
    """A configuration value or file is invalid; the message names the key."""


@dataclass(frozen=True)
class LinkConfig:
    """How the ground station talks MAVLink.

    Attributes:
        url: pymavlink connection string (``udpin:HOST:PORT``, ``udpout:``, ``tcp:``,
            ``tcpin:``, or a serial device path, optionally ``DEVICE,BAUD``). The default
            listens on localhost only; ``udpin:0.0.0.0:14550`` accepts any host that can
            reach the machine (and answers it with commands and heartbeats).
        source_system: our MAVLink system id (GCS convention 255).
        source_component: our component id (190 = MAV_COMP_ID_MISSIONPLANNER, as QGC).
        mavlink2: send MAVLink 2 frames (receiving accepts both versions).
        baud: serial baud rate when `url` is a device without ``,BAUD``.
        heartbeat_period_s: period of our GCS HEARTBEAT.
        heartbeat_timeout_s: a vehicle is "link lost" this long after its last HEARTBEAT.
        rate_window_s: window over which message rates are measured.
        signing_key: MAVLink 2 signing key file ("" = no signing): its first line is the
            passphrase, the key its SHA-256 (as MAVProxy's ``signing setup``); it must
            not be readable by group or others.
    """

    url: str = "udpin:127.0.0.1:14550"
    source_system: int = 255
    source_component: int = 190
    mavlink2: bool = True
    baud: int = 57600
    heartbeat_period_s: float = 1.0
    heartbeat_timeout_s: float = 3.0
    rate_window_s: float = 1.0
    signing_key: str = ""

    def __post_init__(self) -> None:
        _require(bool(self.url.strip()), "link.url", "must not be empty")
        _require(self.mavlink2 or not self.signing_key, "link.signing_key", "needs mavlink2 = true")
        _require(1 <= self.source_system <= 255, "link.source_system", "must be 1-255")
        _require(0 <= self.source_component <= 255, "link.source_component", "must be 0-255")
        _require(self.baud > 0, "link.baud", "must be > 0")
        for name in ("heartbeat_period_s", "heartbeat_timeout_s", "rate_window_s"):
            _require_positive(getattr(self, name), f"link.{name}")


@dataclass(frozen=True)
class LogConfig:
    """Telemetry log (.tlog) recording.

    Attributes:
        enabled: record every connection.
        log_dir: directory for ``YYYYmmdd-HHMMSS-<command>.tlog`` files (relative to the cwd).
    """

    enabled: bool = True
    log_dir: str = "logs"


@dataclass(frozen=True)
class CommandConfig:
    """COMMAND_LONG delivery.

    Attributes:
        ack_timeout_s: wait this long for a COMMAND_ACK before resending.
        retries: resends after the first transmission before giving up.
        in_progress_timeout_s: after a MAV_RESULT_IN_PROGRESS ACK, wait this long for the next.
        vehicle_wait_s: how long CLI commands wait for the vehicle's first HEARTBEAT.
    """

    ack_timeout_s: float = 1.0
    retries: int = 3
    in_progress_timeout_s: float = 10.0
    vehicle_wait_s: float = 10.0

    def __post_init__(self) -> None:
        _require_positive(self.ack_timeout_s, "command.ack_timeout_s")
        _require(self.retries >= 0, "command.retries", "must be >= 0")
        _require_positive(self.in_progress_timeout_s, "command.in_progress_timeout_s")
        _require_positive(self.vehicle_wait_s, "command.vehicle_wait_s")


@dataclass(frozen=True)
class HealthConfig:
    """Health grading thresholds.

    Attributes:
        ratio_amber: a test ratio at or above this is amber (MAVLink guidance 0.5).
        ratio_red: at or above this the measurement is rejected: red (1.0; Mission Planner 0.8).
        vibration_amber_mps2: vibration level at or above this is amber.
        vibration_red_mps2: vibration level at or above this is red.
        estimator_stale_s: ESTIMATOR_STATUS older than this is reported as stale, and an
            estimator's pose older than this is not compared with another's.
        estimator_disagree_horiz_m, estimator_disagree_vert_m, estimator_disagree_deg: two
            estimators of one vehicle (autopilot and companion) further apart than this,
            horizontally (m), vertically (m) or in attitude (deg), are a finding.
    """

    ratio_amber: float = 0.5
    ratio_red: float = 1.0
    vibration_amber_mps2: float = 30.0
    vibration_red_mps2: float = 60.0
    estimator_stale_s: float = 5.0
    estimator_disagree_horiz_m: float = 2.0
    estimator_disagree_vert_m: float = 2.0
    estimator_disagree_deg: float = 3.0

    def __post_init__(self) -> None:
        _require_positive(self.ratio_amber, "health.ratio_amber")
        _require(self.ratio_red > self.ratio_amber, "health.ratio_red", "must exceed ratio_amber")
        _require_positive(self.vibration_amber_mps2, "health.vibration_amber_mps2")
        _require(
            self.vibration_red_mps2 > self.vibration_amber_mps2,
            "health.vibration_red_mps2",
            "must exceed vibration_amber_mps2",
        )
        _require_positive(self.estimator_stale_s, "health.estimator_stale_s")
        _require_positive(self.estimator_disagree_horiz_m, "health.estimator_disagree_horiz_m")
        _require_positive(self.estimator_disagree_vert_m, "health.estimator_disagree_vert_m")
        _require_positive(self.estimator_disagree_deg, "health.estimator_disagree_deg")


@dataclass(frozen=True)
class TelemetryConfig:
    """Telemetry store sizes.

    Attributes:
        history_len: samples kept per plotted series.
        statustext_len: STATUSTEXT entries kept.
    """

    history_len: int = 600
    statustext_len: int = 200

    def __post_init__(self) -> None:
        _require(self.history_len >= 2, "telemetry.history_len", "must be >= 2")
        _require(self.statustext_len >= 1, "telemetry.statustext_len", "must be >= 1")


@dataclass(frozen=True)
class Config:
    """Everything configurable, one table per concern."""

    link: LinkConfig = field(default_factory=LinkConfig)
    log: LogConfig = field(default_factory=LogConfig)
    command: CommandConfig = field(default_factory=CommandConfig)
    health: HealthConfig = field(default_factory=HealthConfig)
    telemetry: TelemetryConfig = field(default_factory=TelemetryConfig)


def load_config(path: Path | None = None) -> Config:
    """Defaults, overridden by the TOML file at `path` if given.

    Raises:
        ConfigError: unreadable file, unknown table or key, wrong type or bad value.
    """
    if path is None:
        return Config()
    try:
        text = read_text(path, MAX_SETTINGS_BYTES)
        check_structure(text, str(path), "toml")
        data = tomllib.loads(text)
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(f"{path}: {exc}") from None
    except FileFormatError as exc:
        raise ConfigError(str(exc)) from None
    return config_from_dict(data, source=str(path))


def config_from_dict(data: dict[str, Any], source: str = "config") -> Config:
    """Build a `Config` from nested dicts shaped like the TOML file.

    Raises:
        ConfigError: as `load_config`.
    """
    tables = {f.name: f for f in dataclasses.fields(Config)}
    unknown = sorted(set(data) - set(tables))
    if unknown:
        raise ConfigError(f"{source}: unknown table(s) {', '.join(unknown)}")
    parts = {}
    for name, table_field in tables.items():
        cls = table_field.default_factory  # type: ignore[misc]
        values = data.get(name, {})
        if not isinstance(values, dict):
            raise ConfigError(f"{source}: [{name}] must be a table")
        parts[name] = _build(cls, values, f"{source}: {name}")
    return Config(**parts)


def with_overrides(config: Config, **tables: dict[str, Any]) -> Config:
    """A copy of `config` with some fields replaced, e.g. ``link={"url": "tcp:x:5760"}``."""
    changed = {name: dataclasses.replace(getattr(config, name), **values) for name, values in tables.items()}
    return dataclasses.replace(config, **changed)


def _build(cls: type, values: dict[str, Any], where: str) -> Any:
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - set(fields))
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {', '.join(unknown)}")
    for key, value in values.items():
        expected = type(getattr(cls(), key))
        ok = isinstance(value, expected) and not (expected is int and isinstance(value, bool))
        if expected is float and isinstance(value, int) and not isinstance(value, bool):
            ok = True
        if not ok:
            raise ConfigError(f"{where}.{key}: expected {expected.__name__}, got {value!r}")
    try:
        return cls(**values)
    except ConfigError as exc:
        raise ConfigError(f"{where.split(':')[0]}: {exc}") from None


def _require(ok: bool, key: str, why: str) -> None:
    if not ok:
        raise ConfigError(f"{key} {why}")


def _require_positive(value: float, key: str) -> None:
    if not (math.isfinite(value) and value > 0):
        raise ConfigError(f"{key} must be a finite number > 0, got {value!r}")
