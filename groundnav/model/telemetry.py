"""Per-vehicle telemetry: the latest message of each type, short histories, decoded snapshots.

`TelemetryStore.ingest(msg, now_s)` runs on the link's receive thread and does
as little as possible (store the message, append history samples, keep the
STATUSTEXT log); `TelemetryStore.snapshot` decodes the latest messages into a
frozen `VehicleSnapshot` in SI units for the UI poll and the CLI. Unknown values
are None, never NaN. Thread-safe.

Estimate messages (attitude, local position, ODOMETRY, ESTIMATOR_STATUS, per-source
NAMED_VALUE_FLOATs) are also kept per component, one `EstimateState` per estimator
(``model/estimates.py``); the vehicle's own fields are the autopilot's (the component
of its HEARTBEAT), so a companion's estimate never overwrites them.
"""

from __future__ import annotations

import math
import threading
from collections import deque
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np

from groundnav.config import TelemetryConfig
from groundnav.link.monitor import is_vehicle_heartbeat
from groundnav.link.signing import UNSIGNED, signing_state
from groundnav.model.estimates import (
    ESTIMATE_MESSAGES,
    ESTIMATOR_MESSAGES,
    MAV_COMP_ID_AUTOPILOT1,
    MAV_FRAME_LOCAL_NED,
    EstimateState,
    component_name,
    euler_from_quaternion,
    quaternion_from_euler,
    unit_quaternion,
)
from groundnav.model.modes import mode_name

_UINT16_MAX = 65535
_UINT8_MAX = 255
_MAV_MODE_FLAG_SAFETY_ARMED = 128

SEVERITY_NAMES = ("EMERGENCY", "ALERT", "CRITICAL", "ERROR", "WARNING", "NOTICE", "INFO", "DEBUG")
#: HEARTBEAT system_status while a vehicle starts up.
MAV_STATE_BOOT = 1
LANDED_STATE_NAMES = ("UNDEFINED", "ON_GROUND", "IN_AIR", "TAKING_OFF", "LANDING")
MISSION_STATE_NAMES = ("UNKNOWN", "NO_MISSION", "NOT_STARTED", "ACTIVE", "PAUSED", "COMPLETE")
GPS_FIX_NAMES = ("NO_GPS", "NO_FIX", "2D_FIX", "3D_FIX", "DGPS", "RTK_FLOAT", "RTK_FIXED", "STATIC", "PPP")

#: ESTIMATOR_STATUS test-ratio fields, in the message's order.
ESTIMATOR_RATIO_FIELDS = ("vel_ratio", "pos_horiz_ratio", "pos_vert_ratio", "mag_ratio", "hagl_ratio", "tas_ratio")

#: Per-source values kept per estimator (a hostile sender's fresh names are dropped beyond it).
NAMED_VALUES_MAX = 128

_STATUSTEXT_CHUNK_LEN = 50
#: Chunks of one text kept at most (MAVLink's chunk_seq is a uint8).
_STATUSTEXT_MAX_CHUNKS = 256
#: Unfinished long texts kept per vehicle; a new one beyond this shows the oldest as received.
STATUSTEXT_PENDING_MAX = 4
#: An unfinished long text is shown as received this long after its first chunk (PX4
#: sends a text's chunks back to back), so a lost last chunk costs no text.
STATUSTEXT_TIMEOUT_S = 2.0


@dataclass(frozen=True)
class StatusText:
    """One STATUSTEXT (long texts reassembled from their chunks).

    Attributes:
        t_s: arrival time (link clock), s.
        severity: MAV_SEVERITY, 0 EMERGENCY ... 7 DEBUG.
        text: the message.
    """

    t_s: float
    severity: int
    text: str

    @property
    def severity_name(self) -> str:
        """``"WARNING"`` etc."""
        return SEVERITY_NAMES[self.severity] if 0 <= self.severity < len(SEVERITY_NAMES) else str(self.severity)


@dataclass(frozen=True)
class GpsState:
    """GPS_RAW_INT, decoded.

    Attributes:
        fix_type: GPS_FIX_TYPE (0 no GPS, 1 no fix, 2 2D, 3 3D, 4 DGPS, 5/6 RTK).
        satellites: satellites visible, None if unknown.
        lat_deg, lon_deg: receiver position, deg.
        alt_amsl_m: receiver altitude above mean sea level, m.
        hdop: horizontal dilution of precision, None if unknown.
        h_acc_m: horizontal accuracy (1 sigma), m, None if unknown.
    """

    fix_type: int
    satellites: int | None
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    hdop: float | None
    h_acc_m: float | None

    @property
    def fix_name(self) -> str:
        """``"3D_FIX"`` etc."""
        return GPS_FIX_NAMES[self.fix_type] if 0 <= self.fix_type < len(GPS_FIX_NAMES) else str(self.fix_type)


@dataclass(frozen=True)
class BatteryState:
    """Battery from SYS_STATUS (or BATTERY_STATUS when SYS_STATUS lacks it).

    Attributes:
        voltage_v: pack voltage, V, None if unknown.
        current_a: current, A, None if unknown.
        remaining_pct: remaining charge, %, None if unknown.
    """

    voltage_v: float | None
    current_a: float | None
    remaining_pct: float | None


@dataclass(frozen=True)
class MissionState:
    """Mission progress from MISSION_CURRENT and MISSION_ITEM_REACHED.

    Attributes:
        current_seq: the item being flown to, None before any MISSION_CURRENT.
        total: items on the vehicle, None if unknown or no mission (65535 on the wire).
        state: MISSION_STATE (0 unknown, 1 none, 2 not started, 3 active, 4 paused, 5 complete).
        last_reached_seq: the last MISSION_ITEM_REACHED seq, None before any.
    """

    current_seq: int | None
    total: int | None
    state: int
    last_reached_seq: int | None

    @property
    def state_name(self) -> str:
        """``"ACTIVE"`` etc."""
        return MISSION_STATE_NAMES[self.state] if 0 <= self.state < len(MISSION_STATE_NAMES) else str(self.state)


@dataclass(frozen=True)
class EstimatorState:
    """ESTIMATOR_STATUS, decoded.

    Attributes:
        t_s: arrival time (link clock), s.
        flags: ESTIMATOR_STATUS_FLAGS bits.
        ratios: test ratio per field name (`ESTIMATOR_RATIO_FIELDS`), NaN omitted.
        pos_horiz_accuracy_m, pos_vert_accuracy_m: 1-sigma position accuracy, m (None if not finite).
    """

    t_s: float
    flags: int
    ratios: MappingProxyType
    pos_horiz_accuracy_m: float | None
    pos_vert_accuracy_m: float | None


@dataclass(frozen=True)
class SensorStatus:
    """SYS_STATUS sensor bits (MAV_SYS_STATUS_SENSOR) and link counters.

    Attributes:
        t_s: arrival time, s.
        present, enabled, health: bit masks.
        load_pct: processor load, %.
        drop_rate_comm_pct: the vehicle's own measured link drop rate, %.
    """

    t_s: float
    present: int
    enabled: int
    health: int
    load_pct: float
    drop_rate_comm_pct: float


@dataclass(frozen=True)
class VibrationState:
    """VIBRATION.

    Attributes:
        t_s: arrival time, s.
        vibration_mps2: (x, y, z) vibration levels, m/s^2.
        clipping: (accel 0, 1, 2) cumulative clip counts.
    """

    t_s: float
    vibration_mps2: tuple[float, float, float]
    clipping: tuple[int, int, int]


@dataclass(frozen=True)
class VehicleSnapshot:
    """Everything known about one vehicle at an instant, SI units, None = not received.

    Attributes:
        sysid: system id.
        t_s: snapshot time (link clock), s.
        autopilot, vehicle_type: HEARTBEAT MAV_AUTOPILOT, MAV_TYPE (None before one).
        base_mode, custom_mode, system_status: HEARTBEAT fields.
        mode: decoded flight mode name (PX4 names), None before a heartbeat.
        armed: from HEARTBEAT base_mode.
        landed_state: MAV_LANDED_STATE number from EXTENDED_SYS_STATE.
        roll_rad, pitch_rad, yaw_rad: ATTITUDE, rad.
        lat_deg, lon_deg, alt_amsl_m, alt_rel_m, heading_deg: GLOBAL_POSITION_INT.
        vel_ned_mps: GLOBAL_POSITION_INT velocity (north, east, down), m/s.
        pos_ned_m, local_vel_ned_mps: LOCAL_POSITION_NED, m and m/s.
        groundspeed_mps: horizontal speed, m/s (VFR_HUD, else from vel_ned).
        home_lat_deg, home_lon_deg, home_alt_amsl_m: HOME_POSITION.
        gps, battery, mission, estimator, sensors, vibration: decoded records.
        named_values: latest NAMED_VALUE_FLOAT value per name.
        statustexts: the STATUSTEXT log, oldest first.
        message_counts: messages ingested per name.
        message_age_s: seconds since the last message of each name.
        estimates: every estimator heard on this system, by component id (the autopilot's too).
        signing: ``"signed"`` (its latest HEARTBEAT carried our key's signature),
            ``"UNSIGNED"``, or ``"signed: no key"`` (it signs and we cannot check).
    """

    sysid: int
    t_s: float
    autopilot: int | None
    vehicle_type: int | None
    base_mode: int | None
    custom_mode: int | None
    system_status: int | None
    mode: str | None
    armed: bool
    landed_state: int
    roll_rad: float | None
    pitch_rad: float | None
    yaw_rad: float | None
    lat_deg: float | None
    lon_deg: float | None
    alt_amsl_m: float | None
    alt_rel_m: float | None
    heading_deg: float | None
    vel_ned_mps: tuple[float, float, float] | None
    pos_ned_m: tuple[float, float, float] | None
    local_vel_ned_mps: tuple[float, float, float] | None
    groundspeed_mps: float | None
    home_lat_deg: float | None
    home_lon_deg: float | None
    home_alt_amsl_m: float | None
    gps: GpsState | None
    battery: BatteryState
    mission: MissionState
    estimator: EstimatorState | None
    sensors: SensorStatus | None
    vibration: VibrationState | None
    named_values: MappingProxyType
    statustexts: tuple[StatusText, ...]
    message_counts: MappingProxyType
    message_age_s: MappingProxyType
    signing: str = UNSIGNED
    estimates: tuple[EstimateState, ...] = ()

    def estimate(self, component: int) -> EstimateState | None:
        """The estimator of `component`, None if it was not heard."""
        return next((e for e in self.estimates if e.component == component), None)

    @property
    def booting(self) -> bool:
        """True while the vehicle heartbeats MAV_STATE_BOOT (its flight computer is still being built)."""
        return self.system_status == MAV_STATE_BOOT

    @property
    def landed_state_name(self) -> str:
        """``"ON_GROUND"`` etc."""
        names = LANDED_STATE_NAMES
        return names[self.landed_state] if 0 <= self.landed_state < len(names) else str(self.landed_state)


class _Estimate:
    """One component's latest estimate messages and per-source values; only touched under the store's lock."""

    __slots__ = ("latest", "arrival_s", "named")

    def __init__(self) -> None:
        self.latest: dict[str, Any] = {}
        self.arrival_s: dict[str, float] = {}
        self.named: dict[str, float] = {}


class _Vehicle:
    """Mutable per-vehicle state; only touched under the store's lock."""

    __slots__ = ("latest", "arrival_s", "counts", "history", "statustexts", "chunks", "named", "reached_seq",
                 "autopilot_component", "estimates")  # fmt: skip

    def __init__(self, config: TelemetryConfig) -> None:
        self.latest: dict[str, Any] = {}
        self.arrival_s: dict[str, float] = {}
        self.counts: dict[str, int] = {}
        self.history: dict[str, deque] = {}
        self.statustexts: deque[StatusText] = deque(maxlen=config.statustext_len)
        #: (component id, text id) -> (first chunk's time, severity, chunks), oldest first.
        self.chunks: dict[tuple[int, int], tuple[float, int, list[str]]] = {}
        self.named: dict[str, float] = {}
        self.reached_seq: int | None = None
        #: The component of its vehicle HEARTBEAT: the one whose estimate is the vehicle's own.
        self.autopilot_component = MAV_COMP_ID_AUTOPILOT1
        self.estimates: dict[int, _Estimate] = {}


class TelemetryStore:
    """The telemetry of every system heard, keyed by system id."""

    def __init__(self, config: TelemetryConfig | None = None) -> None:
        self.config = config or TelemetryConfig()
        self._vehicles: dict[int, _Vehicle] = {}
        self._vehicle_ids: list[int] = []
        self._lock = threading.Lock()
        self._handlers = {
            "HEARTBEAT": self._on_heartbeat,
            "ATTITUDE": self._on_attitude,
            "GLOBAL_POSITION_INT": self._on_global_position,
            "LOCAL_POSITION_NED": self._on_local_position,
            "VFR_HUD": self._on_vfr_hud,
            "STATUSTEXT": self._on_statustext,
            "NAMED_VALUE_FLOAT": self._on_named_value,
            "ESTIMATOR_STATUS": self._on_estimator_status,
            "VIBRATION": self._on_vibration,
            "MISSION_ITEM_REACHED": self._on_item_reached,
            "SYS_STATUS": self._on_sys_status,
        }

    # -- ingest (receive thread) ---------------------------------------------------------

    def ingest(self, msg: Any, now_s: float) -> None:
        """Record one decoded message received at `now_s` (link clock, s)."""
        name = msg.get_type()
        sysid = msg.get_srcSystem()
        with self._lock:
            vehicle = self._vehicles.get(sysid)
            if vehicle is None:
                vehicle = self._vehicles[sysid] = _Vehicle(self.config)
            if name in ESTIMATE_MESSAGES and not self._keep_estimate(vehicle, msg, name, now_s):
                return
            handler = self._handlers.get(name)
            if handler is not None and handler(vehicle, msg, now_s, sysid) is False:
                return
            vehicle.latest[name] = msg
            vehicle.arrival_s[name] = now_s
            vehicle.counts[name] = vehicle.counts.get(name, 0) + 1

    def _keep_estimate(self, vehicle: _Vehicle, msg: Any, name: str, now_s: float) -> bool:
        """Keep an estimate message with its component's; True when it is the autopilot's (the vehicle's own)."""
        component = msg.get_srcComponent()
        record = vehicle.estimates.get(component)
        if record is None:
            record = vehicle.estimates[component] = _Estimate()
        own = component == vehicle.autopilot_component
        if name == "NAMED_VALUE_FLOAT":
            key, value = _text(msg.name), float(msg.value)
            if not math.isfinite(value):
                record.named.pop(key, None)
            elif key in record.named or len(record.named) < NAMED_VALUES_MAX:
                record.named[key] = value
                if not own:  # its own series, for the innovation plots
                    self._push(vehicle, f"{key}@{component}", now_s, value)
        record.latest[name] = msg
        record.arrival_s[name] = now_s
        if not own:
            vehicle.counts[name] = vehicle.counts.get(name, 0) + 1
        return own

    def _push(self, vehicle: _Vehicle, key: str, now_s: float, value: float) -> None:
        if not math.isfinite(value):  # histories never hold NaN or inf
            return
        series = vehicle.history.get(key)
        if series is None:
            series = vehicle.history[key] = deque(maxlen=self.config.history_len)
        series.append((now_s, value))

    def _on_heartbeat(self, vehicle: _Vehicle, msg: Any, now_s: float, sysid: int) -> bool:
        # Heartbeats of cameras, gimbals, companion computers must not overwrite the mode.
        if not is_vehicle_heartbeat(msg):
            return False
        vehicle.autopilot_component = msg.get_srcComponent()
        if sysid not in self._vehicle_ids:
            self._vehicle_ids.append(sysid)
        return True

    def _on_attitude(self, vehicle: _Vehicle, msg: Any, now_s: float, sysid: int) -> bool:
        self._push(vehicle, "roll_rad", now_s, msg.roll)
        self._push(vehicle, "pitch_rad", now_s, msg.pitch)
        self._push(vehicle, "yaw_rad", now_s, msg.yaw)
        return True

    def _on_global_position(self, vehicle: _Vehicle, msg: Any, now_s: float, sysid: int) -> bool:
        self._push(vehicle, "alt_rel_m", now_s, msg.relative_alt / 1e3)
        self._push(vehicle, "lat_deg", now_s, msg.lat / 1e7)
        self._push(vehicle, "lon_deg", now_s, msg.lon / 1e7)
        return True

    def _on_local_position(self, vehicle: _Vehicle, msg: Any, now_s: float, sysid: int) -> bool:
        self._push(vehicle, "north_m", now_s, msg.x)
        self._push(vehicle, "east_m", now_s, msg.y)
        self._push(vehicle, "down_m", now_s, msg.z)
        return True

    def _on_vfr_hud(self, vehicle: _Vehicle, msg: Any, now_s: float, sysid: int) -> bool:
        self._push(vehicle, "groundspeed_mps", now_s, msg.groundspeed)
        self._push(vehicle, "climb_mps", now_s, msg.climb)
        return True

    def _on_sys_status(self, vehicle: _Vehicle, msg: Any, now_s: float, sysid: int) -> bool:
        if msg.voltage_battery != _UINT16_MAX:
            self._push(vehicle, "battery_v", now_s, msg.voltage_battery / 1e3)
        return True

    def _on_statustext(self, vehicle: _Vehicle, msg: Any, now_s: float, sysid: int) -> bool:
        # Reassembly is bounded: STATUSTEXT_PENDING_MAX texts per vehicle, each at most
        # _STATUSTEXT_MAX_CHUNKS chunks and STATUSTEXT_TIMEOUT_S old (hostile chunks with
        # fresh ids were all kept before).
        chunks = vehicle.chunks
        for key, (first_s, _, _) in list(chunks.items()):
            if now_s - first_s > STATUSTEXT_TIMEOUT_S:
                self._flush_statustext(vehicle, key, now_s)
        text = _text(msg.text)
        chunk_id = getattr(msg, "id", 0)
        if not chunk_id:
            vehicle.statustexts.append(StatusText(now_s, int(msg.severity), text))
            return True
        key = (msg.get_srcComponent(), chunk_id)
        if key not in chunks:
            if len(chunks) >= STATUSTEXT_PENDING_MAX:
                self._flush_statustext(vehicle, next(iter(chunks)), now_s)
            chunks[key] = (now_s, int(msg.severity), [])
        parts = chunks[key][2]
        parts.append(text)
        if len(text) < _STATUSTEXT_CHUNK_LEN or len(parts) >= _STATUSTEXT_MAX_CHUNKS:
            self._flush_statustext(vehicle, key, now_s)
        return True

    @staticmethod
    def _flush_statustext(vehicle: _Vehicle, key: tuple[int, int], now_s: float) -> None:
        _, severity, parts = vehicle.chunks.pop(key)
        vehicle.statustexts.append(StatusText(now_s, severity, "".join(parts)))

    def _on_named_value(self, vehicle: _Vehicle, msg: Any, now_s: float, sysid: int) -> bool:
        name = _text(msg.name)
        value = float(msg.value)
        if not math.isfinite(value):
            vehicle.named.pop(name, None)
            return True
        vehicle.named[name] = value
        self._push(vehicle, name, now_s, value)
        return True

    def _on_estimator_status(self, vehicle: _Vehicle, msg: Any, now_s: float, sysid: int) -> bool:
        for field in ESTIMATOR_RATIO_FIELDS:
            self._push(vehicle, field, now_s, getattr(msg, field))
        return True

    def _on_vibration(self, vehicle: _Vehicle, msg: Any, now_s: float, sysid: int) -> bool:
        if not all(map(math.isfinite, (msg.vibration_x, msg.vibration_y, msg.vibration_z))):
            return False  # corrupt: the last good levels stay
        self._push(vehicle, "vibration_x_mps2", now_s, msg.vibration_x)
        self._push(vehicle, "vibration_y_mps2", now_s, msg.vibration_y)
        self._push(vehicle, "vibration_z_mps2", now_s, msg.vibration_z)
        return True

    def _on_item_reached(self, vehicle: _Vehicle, msg: Any, now_s: float, sysid: int) -> bool:
        vehicle.reached_seq = int(msg.seq)
        return True

    # -- queries (any thread) -------------------------------------------------------------

    def vehicles(self) -> list[int]:
        """System ids that sent a vehicle HEARTBEAT, in order of appearance."""
        with self._lock:
            return list(self._vehicle_ids)

    def latest(self, sysid: int, name: str) -> Any | None:
        """The last message `name` from `sysid` (a pymavlink message; treat as read-only)."""
        with self._lock:
            vehicle = self._vehicles.get(sysid)
            return None if vehicle is None else vehicle.latest.get(name)

    def history(self, sysid: int, key: str) -> tuple[np.ndarray, np.ndarray]:
        """(t_s, value) arrays of a plotted series, oldest first; empty if none.

        Keys: ``roll_rad pitch_rad yaw_rad alt_rel_m lat_deg lon_deg north_m east_m down_m
        groundspeed_mps climb_mps battery_v vibration_{x,y,z}_mps2``, the ESTIMATOR_STATUS
        ratio field names and every NAMED_VALUE_FLOAT name (``NAME@COMPONENT`` for those of
        an estimator other than the autopilot's).
        """
        with self._lock:
            vehicle = self._vehicles.get(sysid)
            samples = list(vehicle.history.get(key, ())) if vehicle is not None else []
        if not samples:
            return np.empty(0), np.empty(0)
        arr = np.asarray(samples, dtype=float)
        return arr[:, 0], arr[:, 1]

    def history_keys(self, sysid: int) -> list[str]:
        """The series recorded for `sysid`."""
        with self._lock:
            vehicle = self._vehicles.get(sysid)
            return sorted(vehicle.history) if vehicle is not None else []

    def snapshot(self, sysid: int, now_s: float) -> VehicleSnapshot | None:
        """Decode the latest messages of `sysid`; None if nothing was heard from it."""
        with self._lock:
            vehicle = self._vehicles.get(sysid)
            if vehicle is None:
                return None
            latest = dict(vehicle.latest)
            arrival = dict(vehicle.arrival_s)
            counts = dict(vehicle.counts)
            named = dict(vehicle.named)
            texts = tuple(vehicle.statustexts)
            reached = vehicle.reached_seq
            estimates = [(c, dict(r.latest), dict(r.arrival_s), dict(r.named)) for c, r in sorted(vehicle.estimates.items())
                         if not ESTIMATOR_MESSAGES.isdisjoint(r.latest)]  # fmt: skip
        return _decode(sysid, now_s, latest, arrival, counts, named, texts, reached, tuple(_estimate(*e) for e in estimates))


def _decode(
    sysid: int,
    now_s: float,
    latest: dict[str, Any],
    arrival: dict[str, float],
    counts: dict[str, int],
    named: dict[str, float],
    texts: tuple[StatusText, ...],
    reached: int | None,
    estimates: tuple[EstimateState, ...],
) -> VehicleSnapshot:
    hb = latest.get("HEARTBEAT")
    att = latest.get("ATTITUDE")
    gpi = latest.get("GLOBAL_POSITION_INT")
    lpn = latest.get("LOCAL_POSITION_NED")
    hud = latest.get("VFR_HUD")
    home = latest.get("HOME_POSITION")
    ext = latest.get("EXTENDED_SYS_STATE")
    vel_ned = None if gpi is None else (gpi.vx / 1e2, gpi.vy / 1e2, gpi.vz / 1e2)
    if hud is not None:
        groundspeed = _finite(hud.groundspeed)
    elif vel_ned is not None:
        groundspeed = math.hypot(vel_ned[0], vel_ned[1])
    else:
        groundspeed = None
    return VehicleSnapshot(
        sysid=sysid,
        t_s=now_s,
        autopilot=None if hb is None else hb.autopilot,
        vehicle_type=None if hb is None else hb.type,
        base_mode=None if hb is None else hb.base_mode,
        custom_mode=None if hb is None else hb.custom_mode,
        system_status=None if hb is None else hb.system_status,
        mode=None if hb is None else mode_name(hb.autopilot, hb.base_mode, hb.custom_mode),
        armed=hb is not None and bool(hb.base_mode & _MAV_MODE_FLAG_SAFETY_ARMED),
        signing=signing_state(hb),
        landed_state=0 if ext is None else int(ext.landed_state),
        roll_rad=None if att is None else _finite(att.roll),
        pitch_rad=None if att is None else _finite(att.pitch),
        yaw_rad=None if att is None else _finite(att.yaw),
        lat_deg=None if gpi is None else gpi.lat / 1e7,
        lon_deg=None if gpi is None else gpi.lon / 1e7,
        alt_amsl_m=None if gpi is None else gpi.alt / 1e3,
        alt_rel_m=None if gpi is None else gpi.relative_alt / 1e3,
        heading_deg=None if gpi is None or gpi.hdg == _UINT16_MAX else gpi.hdg / 1e2,
        vel_ned_mps=vel_ned,
        pos_ned_m=None if lpn is None else _vec3(lpn.x, lpn.y, lpn.z),
        local_vel_ned_mps=None if lpn is None else _vec3(lpn.vx, lpn.vy, lpn.vz),
        groundspeed_mps=groundspeed,
        home_lat_deg=None if home is None else home.latitude / 1e7,
        home_lon_deg=None if home is None else home.longitude / 1e7,
        home_alt_amsl_m=None if home is None else home.altitude / 1e3,
        gps=_gps(latest.get("GPS_RAW_INT")),
        battery=_battery(latest.get("SYS_STATUS"), latest.get("BATTERY_STATUS")),
        mission=_mission(latest.get("MISSION_CURRENT"), reached),
        estimator=_estimator(latest.get("ESTIMATOR_STATUS"), arrival.get("ESTIMATOR_STATUS")),
        sensors=_sensors(latest.get("SYS_STATUS"), arrival.get("SYS_STATUS")),
        vibration=_vibration(latest.get("VIBRATION"), arrival.get("VIBRATION")),
        named_values=MappingProxyType(named),
        statustexts=texts,
        message_counts=MappingProxyType(counts),
        message_age_s=MappingProxyType({name: now_s - t for name, t in arrival.items()}),
        estimates=estimates,
    )


def _text(value: Any) -> str:
    if isinstance(value, bytes):
        value = value.decode("utf-8", errors="replace")
    return value.rstrip("\x00")


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def _vec3(x: float, y: float, z: float) -> tuple[float, float, float] | None:
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        return None
    return (float(x), float(y), float(z))


def _gps(msg: Any | None) -> GpsState | None:
    if msg is None:
        return None
    h_acc = getattr(msg, "h_acc", 0)
    return GpsState(
        fix_type=int(msg.fix_type),
        satellites=None if msg.satellites_visible == _UINT8_MAX else int(msg.satellites_visible),
        lat_deg=msg.lat / 1e7,
        lon_deg=msg.lon / 1e7,
        alt_amsl_m=msg.alt / 1e3,
        hdop=None if msg.eph == _UINT16_MAX else msg.eph / 1e2,
        h_acc_m=h_acc / 1e3 if h_acc else None,
    )


def _battery(sys_status: Any | None, battery: Any | None) -> BatteryState:
    voltage = current = remaining = None
    if sys_status is not None:
        if sys_status.voltage_battery not in (0, _UINT16_MAX):
            voltage = sys_status.voltage_battery / 1e3
        if sys_status.current_battery >= 0:
            current = sys_status.current_battery / 1e2
        if sys_status.battery_remaining >= 0:
            remaining = float(sys_status.battery_remaining)
    if battery is not None:
        cells = [v for v in battery.voltages if v != _UINT16_MAX]
        if voltage is None and cells:
            voltage = sum(cells) / 1e3
        if current is None and battery.current_battery >= 0:
            current = battery.current_battery / 1e2
        if remaining is None and battery.battery_remaining >= 0:
            remaining = float(battery.battery_remaining)
    return BatteryState(voltage, current, remaining)


def _mission(current: Any | None, reached: int | None) -> MissionState:
    if current is None:
        return MissionState(None, None, 0, reached)
    total = getattr(current, "total", 0)
    return MissionState(
        current_seq=int(current.seq),
        total=None if total == _UINT16_MAX else int(total),
        state=int(getattr(current, "mission_state", 0)),
        last_reached_seq=reached,
    )


def _estimator(msg: Any | None, t_s: float | None) -> EstimatorState | None:
    if msg is None or t_s is None:
        return None
    ratios = {f: float(getattr(msg, f)) for f in ESTIMATOR_RATIO_FIELDS if math.isfinite(getattr(msg, f))}
    return EstimatorState(
        t_s=t_s,
        flags=int(msg.flags),
        ratios=MappingProxyType(ratios),
        pos_horiz_accuracy_m=_finite(msg.pos_horiz_accuracy),
        pos_vert_accuracy_m=_finite(msg.pos_vert_accuracy),
    )


def _sensors(msg: Any | None, t_s: float | None) -> SensorStatus | None:
    if msg is None or t_s is None:
        return None
    return SensorStatus(
        t_s=t_s,
        present=int(msg.onboard_control_sensors_present),
        enabled=int(msg.onboard_control_sensors_enabled),
        health=int(msg.onboard_control_sensors_health),
        load_pct=msg.load * 0.1,
        drop_rate_comm_pct=msg.drop_rate_comm * 0.01,
    )


def _vibration(msg: Any | None, t_s: float | None) -> VibrationState | None:
    if msg is None or t_s is None:
        return None
    return VibrationState(
        t_s=t_s,
        vibration_mps2=(float(msg.vibration_x), float(msg.vibration_y), float(msg.vibration_z)),
        clipping=(int(msg.clipping_0), int(msg.clipping_1), int(msg.clipping_2)),
    )


def _estimate(component: int, latest: dict[str, Any], arrival: dict[str, float], named: dict[str, float]) -> EstimateState:
    q = att_t = pos = pos_t = None
    for name in sorted(("ATTITUDE_QUATERNION", "ODOMETRY", "ATTITUDE"), key=lambda n: -arrival.get(n, -math.inf)):
        msg = latest.get(name)
        if msg is None:
            continue
        if name == "ATTITUDE":
            angles = (msg.roll, msg.pitch, msg.yaw)
            q = unit_quaternion(quaternion_from_euler(*angles)) if all(map(math.isfinite, angles)) else None
        elif name == "ATTITUDE_QUATERNION":
            q = unit_quaternion((msg.q1, msg.q2, msg.q3, msg.q4))
        else:
            q = unit_quaternion(tuple(msg.q))
        if q is not None:
            att_t = arrival[name]
            break
    for name in sorted(("LOCAL_POSITION_NED", "ODOMETRY"), key=lambda n: -arrival.get(n, -math.inf)):
        msg = latest.get(name)
        if msg is None or (name == "ODOMETRY" and msg.frame_id != MAV_FRAME_LOCAL_NED):
            continue
        pos = _vec3(msg.x, msg.y, msg.z)
        if pos is not None:
            pos_t = arrival[name]
            break
    roll = pitch = yaw = None
    if q is not None:
        roll, pitch, yaw = euler_from_quaternion(q)
    return EstimateState(
        component=component, name=component_name(component), q_wxyz=q, roll_rad=roll, pitch_rad=pitch, yaw_rad=yaw,
        attitude_t_s=att_t, pos_ned_m=pos, position_t_s=pos_t,
        status=_estimator(latest.get("ESTIMATOR_STATUS"), arrival.get("ESTIMATOR_STATUS")),
        named_values=MappingProxyType(named),
    )  # fmt: skip
