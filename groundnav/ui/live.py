"""The TUI's session on a real link: views built from the ground-station core.

`LiveSession` wraps a `Station` (link + tlog + telemetry store). `snapshot()` decodes
the telemetry into frozen views on the UI thread (cheap, never blocks on the link) and
keeps the whole flight's track (a point per 0.5 m moved, relative to home);
requests (commands, mission transfers, parameter sets) each run `Station.run` on a
worker thread and report through callbacks; link events are forwarded at once as
urgent events.
"""

from __future__ import annotations

import dataclasses
import math
import threading
from collections import deque
from collections.abc import Callable
from typing import Any

from groundnav.config import Config, HealthConfig
from groundnav.link.monitor import LinkEvent, LinkEventKind
from groundnav.model.estimates import MAV_COMP_ID_AUTOPILOT1, MAV_COMP_ID_ONBOARD_COMPUTER, EstimateState, component_name
from groundnav.model.health import (
    AIRSPEED_SENSOR_BIT,
    SENSOR_BITS,
    Grade,
    VehicleHealth,
    describe_flags,
    grade_estimator,
    grade_vehicle,
    ratio_grade,
    source_ratios,
    vibration_grade,
)
from groundnav.model.geofence import fence_breached, plan_from_lists, transfer_lists
from groundnav.model.mission import MavCmd, Mission, MissionItem, MissionType, downloaded_plan_meta
from groundnav.model.param_meta import ParamMeta
from groundnav.model.telemetry import VehicleSnapshot
from groundnav.protocol import command as cmd
from groundnav.protocol.mission import MissionClear, MissionDownload, MissionSetCurrent, MissionUpload
from groundnav.protocol.param_fetch import HASH_CHECK, fetch_vehicle_params
from groundnav.protocol.params import ParamRead, ParamSet, decode_value, param_name
from groundnav.station import Station
from groundnav.ui.commands import Command
from groundnav.model.geodesy import geodetic_to_local_ne, local_ne_to_geodetic
from groundnav.ui.mission_edit import is_positional
from groundnav.ui.session import DoneCallback, DownloadCallback, Outcome, ProgressCallback, UrgentEvent
from groundnav.ui.views import (
    LINK_LOST,
    LINK_OK,
    LINK_WAITING,
    AttitudeView,
    EstimatorView,
    FlightView,
    HealthView,
    LogLine,
    MapView,
    ParamView,
    RatioView,
    SensorView,
    Snapshot,
    StatusView,
)

#: Points of track and of innovation history handed to the widgets.
TRACK_POINTS = 300
#: The session's own track: a point each time the vehicle moved this far, up to TRACK_KEEP points.
TRACK_STEP_M = 0.5
TRACK_KEEP = 5000
INNOVATION_POINTS = 120
#: Messages kept for the log's catch-up.
LOG_KEEP = 100
#: Severity at or below which a STATUSTEXT is urgent (CRITICAL: failsafes).
URGENT_SEVERITY = 2
SEV_CRITICAL, SEV_NOTICE = 2, 5
#: Words that mark a STATUSTEXT as an arming-check reason.
_ARMING_WORDS = ("arm", "preflight", "pre-flight", "prearm")
_INNOVATION_SUFFIX = "_inn"

#: The vehicle's cruise speed parameter (PX4), which a downloaded plan's speeds come from.
_CRUISE_PARAM = "MPC_XY_CRUISE"


def _breached(snap: VehicleSnapshot) -> bool:
    """The vehicle's SYS_STATUS reports a geofence breach."""
    sensors = snap.sensors
    return sensors is not None and fence_breached(sensors.present, sensors.enabled, sensors.health)


def _nan(value: float | None) -> float:
    return math.nan if value is None else float(value)


def _ratio_text(value: float) -> str:
    return f"{value:.2f}" if math.isfinite(value) else "n/a"


def _shown_grade(value: float, rule: Callable[[float, HealthConfig], Grade], config: HealthConfig) -> str:
    """The model's grade of a shown value, "unknown" when there is no finite value to grade."""
    return rule(value, config).value if math.isfinite(value) else "unknown"


def _whole(seconds: float) -> float:
    """Seconds rounded down to whole ones (non-finite values unchanged)."""
    return float(math.floor(seconds)) if math.isfinite(seconds) else seconds


#: What the session keeps per vehicle: parked while another vehicle is followed
#: (`LiveSession.next_vehicle`), so each keeps its own parameters, mission, track and log.
_PER_VEHICLE = (
    "_params", "_params_expected", "_params_tuple", "_log", "_log_total", "_last_text",
    "_armed_since_s", "_flight_time_s", "_mission", "_track", "_synced", "_synced_seq", "_estimate_component",
)  # fmt: skip
#: What is downloaded when a vehicle is first heard (sync on connect), one transfer per
#: mission type, and offered to the planner as one plan.
SYNC_MISSION_TYPES = (MissionType.MISSION, MissionType.FENCE, MissionType.RALLY)

def _as_seen_by(snap: VehicleSnapshot, estimate: EstimateState | None, stale_s: float) -> VehicleSnapshot:
    """The snapshot with its attitude and position from `estimate` (as is for the autopilot's or None).

    A companion's position is about the autopilot's origin, so its offset from the autopilot's own
    local position, applied to the autopilot's global position, places it; parts older than
    `stale_s` are unknown, never a frozen last value.
    """
    if estimate is None or estimate.component == MAV_COMP_ID_AUTOPILOT1:
        return snap
    now = snap.t_s
    fresh_att = estimate.attitude_t_s is not None and now - estimate.attitude_t_s <= stale_s
    ap = snap.estimate(MAV_COMP_ID_AUTOPILOT1)
    lat = lon = alt_rel = alt_amsl = None
    if (estimate.pos_ned_m is not None and estimate.position_t_s is not None and now - estimate.position_t_s <= stale_s
            and ap is not None and ap.pos_ned_m is not None and snap.lat_deg is not None and snap.lon_deg is not None):
        dn, de, dd = (a - b for a, b in zip(estimate.pos_ned_m, ap.pos_ned_m))
        lat, lon = local_ne_to_geodetic(dn, de, snap.lat_deg, snap.lon_deg)
        alt_rel = None if snap.alt_rel_m is None else snap.alt_rel_m - dd
        alt_amsl = None if snap.alt_amsl_m is None else snap.alt_amsl_m - dd
    return dataclasses.replace(
        snap, roll_rad=estimate.roll_rad if fresh_att else None, pitch_rad=estimate.pitch_rad if fresh_att else None,
        yaw_rad=estimate.yaw_rad if fresh_att else None, lat_deg=lat, lon_deg=lon, alt_rel_m=alt_rel, alt_amsl_m=alt_amsl,
    )  # fmt: skip


def _thin(values: list, n: int) -> list:
    if len(values) <= n:
        return values
    step = len(values) / n
    return [values[int(i * step)] for i in range(n - 1)] + [values[-1]]


class LiveSession:
    """A `Session` on an open `Station`.

    Args:
        station: The open station (this session closes it).
        sysid: The vehicle to follow; the first heard when None.
    """

    def __init__(self, station: Station, sysid: int | None = None) -> None:
        self.station = station
        self.config: Config = station.config
        self._sysid = sysid
        self._urgent: Callable[[UrgentEvent], None] | None = None
        self._lock = threading.Lock()
        #: One mission-protocol transfer at a time on the link: the sync on connect, the user's
        #: uploads, downloads and clears share the vehicle's one transfer slot per partner.
        self._transfer_lock = threading.Lock()
        self._params: dict[str, ParamView] = {}
        self._params_expected = 0
        self._params_tuple: tuple[ParamView, ...] = ()
        self._param_meta: dict[str, ParamMeta] = {}
        self._params_fetching = False
        self._params_fetched_for: int | None = None
        self._log: deque[LogLine] = deque(maxlen=LOG_KEEP)
        self._log_total = 0
        self._last_text: Any = None
        self._armed_since_s: float | None = None
        self._flight_time_s = 0.0
        self._mission: Mission | None = None
        self._track: deque[tuple[float, float]] = deque(maxlen=TRACK_KEEP)
        self._synced: Mission | None = None
        self._synced_seq = 0
        #: The estimator whose attitude and position the screens show (component id; None: the autopilot's).
        self._estimate_component: int | None = None
        self._fresh = {name: getattr(self, name) for name in _PER_VEHICLE}
        self._parked: dict[int, dict[str, Any]] = {}
        self._workers: list[threading.Thread] = []
        #: Log times are shown as seconds since the session started (link clock).
        self._t0_s = station.link.now_s()
        self._unsubscribe = [
            station.link.subscribe_events(self._on_link_event),
            station.link.subscribe(self._on_message),
        ]

    # ----- link thread ------------------------------------------------------------

    def _on_link_event(self, event: LinkEvent) -> None:
        state = LINK_LOST if event.kind is LinkEventKind.LOST else LINK_OK
        severity = SEV_CRITICAL if event.kind is LinkEventKind.LOST else SEV_NOTICE
        self._post(UrgentEvent(state, LogLine(event.t_s - self._t0_s, severity, event.describe())))
        if event.kind is LinkEventKind.FOUND:
            sysid = event.sysid
            threading.Thread(target=lambda: self._sync(sysid), daemon=True, name="groundnav-sync").start()

    def _sync(self, sysid: int) -> None:
        """Download what a vehicle just heard holds (worker thread): mission, fence and rally, one plan."""
        link = self.config.link
        lists: list[tuple[MissionItem, ...]] = []
        result: Any = None
        for mission_type in SYNC_MISSION_TYPES:
            machine = MissionDownload(sysid, 1, mission_type=mission_type, own_system=link.source_system,
                                      own_component=link.source_component)  # fmt: skip
            try:
                result = self._run(machine, timeout_s=60.0)
            except Exception as exc:  # noqa: BLE001 - reported, never raised
                result = exc
            if not getattr(result, "ok", False):
                break
            lists.append(machine.items)
        mission = None
        if len(lists) == len(SYNC_MISSION_TYPES):
            try:
                mission = plan_from_lists(*lists)
            except ValueError as exc:  # a malformed fence or rally list on the vehicle
                result = exc
        with self._lock:
            state = self._state_of(sysid)
            if mission is not None:
                state["_synced"] = mission  # the planner is offered it (`Snapshot.vehicle_mission`)
                state["_synced_seq"] += 1
                if state["_mission"] is None:
                    state["_mission"] = mission
            else:  # a warning in that vehicle's log, not an alarm
                state["_log"].append(LogLine(self.station.link.now_s() - self._t0_s, 4, f"mission not synced: {result}"))
                state["_log_total"] += 1

    def _state_of(self, sysid: int) -> dict[str, Any]:
        """The per-vehicle attributes of ``sysid``: ours when followed, else its parked set (lock held)."""
        return self.__dict__ if sysid == self.sysid else self._parked.setdefault(sysid, self._new_state())

    def _on_message(self, msg: Any, now_s: float) -> None:
        kind = msg.get_type()
        if kind == "PARAM_VALUE":
            value, is_int = decode_value(msg)
            view = ParamView(param_name(msg), value, is_int)
            if view.name == HASH_CHECK:  # the table's hash, not a parameter
                return
            with self._lock:
                if msg.get_srcSystem() != self._sysid and self._sysid is not None:
                    self._store_parked(msg.get_srcSystem(), view, int(msg.param_count))
                    return
                self._params[view.name] = view
                self._params_expected = int(msg.param_count)
                self._params_tuple = ()
        elif kind == "STATUSTEXT" and msg.severity <= URGENT_SEVERITY:
            text = msg.text.decode("utf-8", "replace") if isinstance(msg.text, bytes) else str(msg.text)
            self._post(UrgentEvent("", LogLine(now_s - self._t0_s, int(msg.severity), text.rstrip("\x00"))))

    def _store_parked(self, sysid: int, view: ParamView, expected: int) -> None:
        """A parameter of a vehicle not followed now: into its parked state (lock held)."""
        state = self._state_of(sysid)
        state["_params"][view.name] = view
        state["_params_expected"] = expected
        state["_params_tuple"] = ()

    def _new_state(self) -> dict[str, Any]:
        state = dict(self._fresh)
        state.update(_params={}, _log=deque(maxlen=LOG_KEEP), _track=deque(maxlen=TRACK_KEEP))
        return state

    def _post(self, event: UrgentEvent) -> None:
        handler = self._urgent
        if handler is not None:
            handler(event)

    # ----- Session -----------------------------------------------------------------

    def set_urgent_handler(self, handler: Callable[[UrgentEvent], None]) -> None:
        """Register the urgent-event callback (called from the link thread)."""
        self._urgent = handler

    @property
    def sysid(self) -> int | None:
        """The vehicle followed, once heard."""
        if self._sysid is None:
            vehicles = self.station.telemetry.vehicles()
            if vehicles:
                self._sysid = vehicles[0]
        return self._sysid

    def vehicles(self) -> list[int]:
        """System ids of every vehicle heard, ascending."""
        return sorted(self.station.telemetry.vehicles())

    def next_vehicle(self) -> Outcome:
        """Follow the next vehicle heard (by system id, wrapping round); each keeps its own state."""
        vehicles = self.vehicles()
        current = self.sysid
        if current is None:
            return Outcome(False, "no vehicle heard yet")
        later = [v for v in vehicles if v > current]
        return self.select_vehicle(later[0] if later else vehicles[0])

    def select_vehicle(self, sysid: int) -> Outcome:
        """Follow vehicle ``sysid``: park what the session holds for the one followed now."""
        if sysid not in self.vehicles():
            return Outcome(False, f"vehicle {sysid} not heard")
        with self._lock:
            if sysid != self._sysid:
                if self._sysid is not None:
                    self._parked[self._sysid] = {name: getattr(self, name) for name in _PER_VEHICLE}
                for name, value in (self._parked.pop(sysid, None) or self._new_state()).items():
                    setattr(self, name, value)
                self._sysid = sysid
        return Outcome(True, f"following vehicle {sysid} ({len(self.vehicles())} heard)")

    def estimators(self) -> list[int]:
        """Component ids of the followed vehicle's estimators, ascending."""
        sysid = self.sysid
        snap = None if sysid is None else self.station.snapshot(sysid)
        return [] if snap is None else [e.component for e in snap.estimates]

    def next_estimator(self) -> Outcome:
        """Follow the followed vehicle's next estimator (by component id, wrapping round)."""
        components = self.estimators()
        if not components:
            return Outcome(False, "no estimator heard yet")
        current = self._estimate_component if self._estimate_component in components else components[0]
        later = [c for c in components if c > current]
        return self.select_estimator(str(later[0] if later else components[0]))

    def select_estimator(self, which: str) -> Outcome:
        """Follow one estimator: ``autopilot``, ``companion``, ``next`` or a component id."""
        if which == "next":
            return self.next_estimator()
        names = {"autopilot": MAV_COMP_ID_AUTOPILOT1, "companion": MAV_COMP_ID_ONBOARD_COMPUTER}
        component = names.get(which)
        if component is None:
            try:
                component = int(which)
            except ValueError:
                return Outcome(False, f"unknown estimator {which!r}: autopilot, companion, next or a component id")
        components = self.estimators()
        if component not in components:
            heard = ", ".join(f"{component_name(c)} ({c})" for c in components) or "none"
            return Outcome(False, f"no estimator from component {component}; heard: {heard}")
        self._estimate_component = component
        return Outcome(True, f"following the {component_name(component)} estimate (component {component})")

    def snapshot(self) -> Snapshot:
        """Decode the telemetry into the screens' views (and fetch the parameters once a vehicle is heard)."""
        sysid = self.sysid
        if sysid is not None and self._params_fetched_for != sysid:
            self._params_fetched_for = sysid
            self.fetch_params(sysid, lambda outcome: None)
        snap = None if sysid is None else self.station.snapshot(sysid)
        if snap is None:
            return Snapshot(status=StatusView(link_state=LINK_WAITING), params=self._param_views(), params_expected=self._params_expected)
        stats = self.station.link.stats(sysid)
        self._track_flight_time(snap)
        chosen = None if self._estimate_component is None else snap.estimate(self._estimate_component)
        health = grade_vehicle(snap, self.config.health, None if chosen is None else chosen.component)
        vehicle_snap, snap = snap, _as_seen_by(snap, chosen, self.config.health.estimator_stale_s)
        shown_estimate = chosen or vehicle_snap.estimate(MAV_COMP_ID_AUTOPILOT1)
        status = StatusView(
            link_state=LINK_OK if stats is not None and stats.connected else LINK_LOST,
            link_loss_pct=0.0 if stats is None else stats.loss_pct,
            # whole seconds: the status line and banner show no more, and an unchanged view costs no repaint
            heartbeat_age_s=_whole(math.nan if stats is None else stats.heartbeat_age_s),
            mode=snap.mode or "-",
            armed=snap.armed,
            gps_fix_type=0 if snap.gps is None else snap.gps.fix_type,
            satellites=0 if snap.gps is None or snap.gps.satellites is None else snap.gps.satellites,
            battery_v=_nan(snap.battery.voltage_v),
            battery_pct=_nan(snap.battery.remaining_pct),
            estimator_grade=health.grade.value,
            wp_current=-1 if snap.mission.current_seq is None else snap.mission.current_seq,
            wp_total=snap.mission.total or 0,
            wp_dist_m=self._wp_distance(snap),
            flight_time_s=_whole(self._flight_time_s),
            booting=snap.booting,
            signing=snap.signing,
            sysid=sysid,
            vehicles=len(self.vehicles()),
            estimator_source="" if len(snap.estimates) < 2 or shown_estimate is None else shown_estimate.name,
            fence_breached=_breached(snap),
        )
        self._collect_texts(snap)
        return Snapshot(
            status=status,
            attitude=AttitudeView(_nan(snap.roll_rad), _nan(snap.pitch_rad), _nan(snap.yaw_rad)),
            flight=FlightView(
                lat_deg=_nan(snap.lat_deg),
                lon_deg=_nan(snap.lon_deg),
                alt_rel_m=_nan(snap.alt_rel_m),
                alt_amsl_m=_nan(snap.alt_amsl_m),
                groundspeed_mps=_nan(snap.groundspeed_mps),
                climb_mps=math.nan if snap.vel_ned_mps is None else -snap.vel_ned_mps[2],
                landed_state=snap.landed_state_name,
            ),
            map=self._map(snap),
            health=self._health(sysid, snap, health, chosen),
            message_count=self._log_total,
            messages=tuple(self._log),
            params=self._param_views(),
            params_expected=self._params_expected,
            vehicle_mission=self._synced,
            vehicle_mission_seq=self._synced_seq,
        )

    def _track_flight_time(self, snap: VehicleSnapshot) -> None:
        if snap.armed and self._armed_since_s is None:
            self._armed_since_s = snap.t_s - self._flight_time_s
        elif not snap.armed:
            self._armed_since_s = None
        if self._armed_since_s is not None:
            self._flight_time_s = snap.t_s - self._armed_since_s

    def _wp_distance(self, snap: VehicleSnapshot) -> float:
        seq = snap.mission.current_seq
        mission = self._mission
        if mission is None or seq is None or not 0 <= seq < len(mission.items) or snap.lat_deg is None or snap.lon_deg is None:
            return math.nan
        item = mission.items[seq]
        if not is_positional(item):
            return math.nan
        n, e = geodetic_to_local_ne(item.lat_deg, item.lon_deg, snap.lat_deg, snap.lon_deg)
        return math.hypot(n, e)

    def _collect_texts(self, snap: VehicleSnapshot) -> None:
        texts = snap.statustexts
        start = 0
        if self._last_text is not None:
            for i in range(len(texts) - 1, -1, -1):
                if texts[i] is self._last_text:
                    start = i + 1
                    break
        for t in texts[start:]:
            self._log.append(LogLine(t.t_s - self._t0_s, t.severity, t.text))
            self._log_total += 1
        if texts:
            self._last_text = texts[-1]

    def _map(self, snap: VehicleSnapshot) -> MapView:
        if snap.home_lat_deg is None or snap.home_lon_deg is None:
            return MapView(fence_breached=_breached(snap))
        home = (snap.home_lat_deg, snap.home_lon_deg)
        vehicle = None
        if snap.lat_deg is not None and snap.lon_deg is not None:
            vehicle = geodetic_to_local_ne(snap.lat_deg, snap.lon_deg, *home)
            last = self._track[-1] if self._track else None
            if last is None or math.hypot(vehicle[0] - last[0], vehicle[1] - last[1]) >= TRACK_STEP_M:
                self._track.append(vehicle)
        return MapView(
            vehicle_ne_m=vehicle,
            heading_rad=_nan(snap.yaw_rad),
            track_ne_m=tuple(_thin(list(self._track), TRACK_POINTS)),
            current_wp=self._positional_index(snap.mission.current_seq),
            home_lat_deg=home[0],
            home_lon_deg=home[1],
            fence_breached=_breached(snap),
        )

    def _positional_index(self, seq: int | None) -> int:
        mission = self._mission
        if mission is None or seq is None or not 0 <= seq < len(mission.items) or not is_positional(mission.items[seq]):
            return -1
        return sum(1 for item in mission.items[:seq] if is_positional(item))

    def _health(self, sysid: int, snap: VehicleSnapshot, health: VehicleHealth, chosen: EstimateState | None) -> HealthView:
        airspeed = snap.sensors is not None and bool(snap.sensors.present & AIRSPEED_SENSOR_BIT)
        cfg = self.config.health
        ratios = tuple(RatioView(row.label, row.value, "  ".join(f"{name} {_ratio_text(v)}" for name, v in row.raw),
                                 _shown_grade(row.value, ratio_grade, cfg))
                       for row in source_ratios(health.estimator.ratios, airspeed))
        reports = (health.estimator, health.agreement, health.sensors, health.vibration)
        findings = tuple(f.text for report in reports for f in report.findings)
        sensors: tuple[SensorView, ...] = ()
        if snap.sensors is not None:
            s = snap.sensors
            sensors = tuple(
                SensorView(label, bool(s.present & bit), bool(s.enabled & bit), bool(s.health & bit)) for bit, label, _ in SENSOR_BITS
            )
        vib = snap.vibration
        innovations = []
        own = "" if chosen is None or chosen.component == MAV_COMP_ID_AUTOPILOT1 else f"@{chosen.component}"
        for key in self.station.telemetry.history_keys(sysid):
            if key.endswith(_INNOVATION_SUFFIX + own):
                _, values = self.station.telemetry.history(sysid, key)
                innovations.append((key.removesuffix(own), tuple(values[-INNOVATION_POINTS:].tolist())))
        status = snap.estimator if chosen is None else chosen.status
        reasons: list[str] = []
        for t in snap.statustexts:
            if t.severity <= 4 and any(w in t.text.lower() for w in _ARMING_WORDS) and t.text not in reasons:
                reasons.append(t.text)
        return HealthView(
            grade=health.grade.value,
            ratios=ratios,
            flags=tuple(describe_flags(status.flags)) if status is not None else (),
            findings=findings,
            sensors=sensors,
            vibration_mps2=vib.vibration_mps2 if vib is not None else (math.nan,) * 3,
            vibration_grades=tuple(_shown_grade(v, vibration_grade, cfg) for v in vib.vibration_mps2) if vib is not None
            else ("unknown",) * 3,
            clipping=vib.clipping if vib is not None else (0, 0, 0),
            arming_reasons=tuple(reasons[-5:]),
            innovations=tuple(innovations),
            estimators=self._estimator_views(snap, health, chosen) if len(snap.estimates) > 1 else (),
        )

    def _estimator_views(self, snap: VehicleSnapshot, health: VehicleHealth, chosen: EstimateState | None) -> tuple[EstimatorView, ...]:
        """One row per estimator: its own grade and its difference from the autopilot's."""
        fix = None if snap.gps is None else snap.gps.fix_type
        followed = MAV_COMP_ID_AUTOPILOT1 if chosen is None else chosen.component
        by_component = {d.component: d for d in health.differences}
        rows = []
        for e in snap.estimates:
            grade = grade_estimator(e.status, e.named_values, snap.t_s, fix, self.config.health).grade  # type: ignore[arg-type]
            d = by_component.get(e.component)
            rows.append(EstimatorView(
                e.name, e.component, e.component == followed, grade.value,
                math.nan if d is None else d.horizontal_m, math.nan if d is None else d.vertical_m,
                math.nan if d is None else d.attitude_deg,
            ))  # fmt: skip
        return tuple(rows)

    def _param_views(self) -> tuple[ParamView, ...]:
        with self._lock:
            if not self._params_tuple and self._params:
                self._params_tuple = tuple(
                    _with_meta(p, self._param_meta.get(p.name)) for p in sorted(self._params.values(), key=lambda p: p.name)
                )
            return self._params_tuple

    def fetch_params(self, sysid: int, done: DoneCallback) -> None:
        """Fetch metadata (cached per vehicle) and every value in a worker; the table fills as they arrive."""
        from groundnav.formats.param_cache import ParamCache

        if self._params_fetching:
            done(Outcome(False, "a parameter download is already running"))
            return
        self._params_fetching = True

        def note(line: str) -> None:
            self._note(SEV_NOTICE, f"params: {line}")

        def work() -> None:
            try:
                result = fetch_vehicle_params(self.station, sysid, ParamCache(), on_note=note)
            except Exception as exc:  # noqa: BLE001 - reported, never raised into the UI
                self._params_fetching = False
                done(Outcome(False, f"parameter download failed: {exc}"))
                return
            with self._lock:
                self._param_meta = result.metadata
                for p in result.values.values():  # from the cache, no PARAM_VALUE stream came
                    self._params.setdefault(p.name, ParamView(p.name, p.value, p.is_int))
                if result.values:
                    self._params_expected = len(result.values)
                self._params_tuple = ()
            self._params_fetching = False
            done(Outcome(result.complete, result.text[-1]))

        self._spawn(work)

    def _note(self, severity: int, text: str) -> None:
        self._post(UrgentEvent("", LogLine(self.station.link.now_s() - self._t0_s, severity, text)))

    # ----- requests (worker threads) -------------------------------------------------

    def _spawn(self, work: Callable[[], None]) -> None:
        thread = threading.Thread(target=work, daemon=True, name="groundnav-request")
        self._workers = [t for t in self._workers if t.is_alive()] + [thread]
        thread.start()

    def _run(self, machine: Any, timeout_s: float) -> Any:
        if isinstance(machine, (MissionUpload, MissionDownload, MissionClear)):  # after the one in progress (sync)
            with self._transfer_lock:
                return self.station.run(machine, timeout_s=timeout_s)
        return self.station.run(machine, timeout_s=timeout_s)

    def _no_vehicle(self) -> Outcome | None:
        return Outcome(False, "no vehicle heard yet") if self.sysid is None else None

    def run_command(self, command: Command, done: DoneCallback) -> None:
        """Send a vehicle command; done gets the COMMAND_ACK (or the transfer result)."""
        refused = self._no_vehicle()
        if refused:
            done(refused)
            return
        sysid = self.sysid
        own = self.config.link.source_system
        try:
            machine = self._machine_for(command, sysid, own)
        except ValueError as exc:
            done(Outcome(False, str(exc)))
            return
        if machine is None:  # param fetch: metadata and the whole list, completed by index
            self.fetch_params(sysid, done)
            return

        def work() -> None:
            try:
                result = self._run(machine, timeout_s=30.0)
            except Exception as exc:  # noqa: BLE001 - any failure is reported, never raised into the UI
                done(Outcome(False, f"failed: {exc}"))
                return
            # A command's ACK by name (ACCEPTED, DENIED, TIMEOUT...); a mission transfer's result line.
            text = result.result_name if hasattr(result, "result_name") else str(result)
            done(Outcome(bool(result.ok), text))

        self._spawn(work)

    def _machine_for(self, command: Command, sysid: int, own: int) -> Any:
        c = self.config.command
        action = command.action
        if action == "param_fetch":
            return None
        if action == "wp_set":
            return MissionSetCurrent(int(command.value), sysid, 1, own_system=own)
        if action == "wp_clear":
            return MissionClear(sysid, 1, own_system=own)
        if action == "arm":
            request = cmd.arm()
        elif action == "disarm":
            request = cmd.disarm()
        elif action == "set_mode":
            request = cmd.set_mode(command.mode)
        elif action == "mission_start":
            request = cmd.mission_start()
        elif action == "takeoff":
            request = cmd.takeoff(self._takeoff_amsl(command.value, sysid))
        else:
            raise ValueError(f"{command.text}: not a vehicle command")
        return cmd.CommandSender(
            request,
            sysid,
            1,
            source_system=own,
            ack_timeout_s=c.ack_timeout_s,
            retries=c.retries,
            in_progress_timeout_s=c.in_progress_timeout_s,
        )

    def _takeoff_amsl(self, alt_rel_m: float, sysid: int) -> float | None:
        if math.isnan(alt_rel_m):
            return None
        snap = self.station.snapshot(sysid)
        if snap is None or snap.home_alt_amsl_m is None:
            raise ValueError("takeoff ALT_M needs the vehicle's home altitude, which has not arrived yet")
        return snap.home_alt_amsl_m + alt_rel_m

    def upload_mission(self, mission: Mission, progress: ProgressCallback, done: DoneCallback) -> None:
        """Upload the mission's items (never the planned home), then its geofence and rally points."""
        refused = self._no_vehicle()
        if refused:
            done(refused)
            return
        lists = transfer_lists(mission)
        total = max(1, sum(len(items) for _, _, items in lists))

        def work() -> None:
            said: list[str] = []
            sent = 0
            for name, kind, items in lists:
                before = sent
                machine = MissionUpload(
                    items, self.sysid, 1, mission_type=kind,
                    on_progress=lambda n, _total, before=before: progress((before + n) / total),
                    own_system=self.config.link.source_system,
                    own_component=self.config.link.source_component,
                )  # fmt: skip
                try:
                    result = self._run(machine, timeout_s=30.0 + 0.5 * len(items))
                except Exception as exc:  # noqa: BLE001
                    done(Outcome(False, "; ".join([*said, f"{name}: failed: {exc}"])))
                    return
                said.append(f"{name}: {result}")
                sent += len(items)
                if not result.ok:
                    done(Outcome(False, "; ".join(said)))
                    return
            self._mission = mission
            done(Outcome(True, "; ".join(said)))

        self._spawn(work)

    def download_mission(self, progress: ProgressCallback, done: DownloadCallback) -> None:
        """Download the vehicle's mission items, geofence and rally points."""
        refused = self._no_vehicle()
        if refused:
            done(refused, None)
            return
        # (list, where its progress starts, its share of the bar): the mission is most of the work.
        kinds = ((MissionType.MISSION, 0.0, 0.8), (MissionType.FENCE, 0.8, 0.1), (MissionType.RALLY, 0.9, 0.1))

        def work() -> None:
            got: list[tuple[MissionItem, ...]] = []
            said: list[str] = []
            for kind, start, share in kinds:
                machine = MissionDownload(
                    self.sysid, 1, mission_type=kind,
                    on_progress=lambda n, total, start=start, share=share: progress(start + share * n / max(total, 1)),
                    own_system=self.config.link.source_system,
                    own_component=self.config.link.source_component,
                )  # fmt: skip
                try:
                    result = self._run(machine, timeout_s=60.0)
                except Exception as exc:  # noqa: BLE001
                    done(Outcome(False, f"failed: {exc}"), None)
                    return
                if not result.ok:
                    done(Outcome(False, f"{kind.name.lower()}: {result}"), None)
                    return
                got.append(machine.items)
                said.append(f"{kind.name.lower()}: {result}")
            try:
                mission = plan_from_lists(*got)
            except ValueError as exc:
                done(Outcome(False, f"the vehicle's fence or rally list is not valid: {exc}"), None)
                return
            meta = downloaded_plan_meta(got[0], self._cruise_speed_mps(got[0]))
            mission = self._mission = dataclasses.replace(mission, meta=meta)
            done(Outcome(True, "; ".join(said)), mission)

        self._spawn(work)

    def _cruise_speed_mps(self, items: tuple[MissionItem, ...]) -> float | None:
        """The vehicle's MPC_XY_CRUISE for a downloaded plan's speeds (QGC's rule), unless a
        DO_CHANGE_SPEED sets them; from the fetched parameters, else read once (None if unread)."""
        if any(item.command == MavCmd.DO_CHANGE_SPEED for item in items):
            return None
        with self._lock:
            known = self._params.get(_CRUISE_PARAM)
        if known is not None:
            return known.value
        read = ParamRead(_CRUISE_PARAM, target_system=self.sysid)
        try:
            result = self._run(read, timeout_s=read.timeout_s + 1.0)
        except Exception:  # noqa: BLE001  (a failed read leaves the default speeds)
            return None
        return result.echoed if result is not None and result.ok else None

    def set_param(self, name: str, value: float, done: DoneCallback) -> None:
        """Set a parameter and wait for its echo."""
        refused = self._no_vehicle()
        if refused:
            done(refused)
            return
        with self._lock:
            known = self._params.get(name)
        machine = ParamSet(name, value, known.is_int if known else False, self.sysid)

        def work() -> None:
            try:
                result = self._run(machine, timeout_s=10.0)
            except Exception as exc:  # noqa: BLE001
                done(Outcome(False, f"failed: {exc}"))
                return
            done(Outcome(result.ok, result.text))

        self._spawn(work)

    def close(self) -> None:
        """Stop forwarding, close the station, wait briefly for request threads."""
        for unsubscribe in self._unsubscribe:
            unsubscribe()
        self.station.close()
        for thread in self._workers:
            thread.join(timeout=1.0)


def _with_meta(view: ParamView, meta: ParamMeta | None) -> ParamView:
    """A parameter's view with what the vehicle's metadata says about it."""
    if meta is None:
        return view
    return dataclasses.replace(
        view, min_value=meta.min, max_value=meta.max, units=meta.units, description=meta.description,
        long_description=meta.long_description, default=meta.default, decimals=meta.decimals, values=meta.values,
    )  # fmt: skip
