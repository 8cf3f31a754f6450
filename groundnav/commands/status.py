"""`groundnav status [--json]`: wait for the vehicle, print one telemetry snapshot, exit.

With ``--json`` stdout carries only one JSON object whose fixed keys are
``sysid mode armed signing landed_state lat_deg lon_deg alt_rel_m battery{voltage_v,
remaining_pct} gps{fix_type, satellites} estimator{grade, ratios, findings}``
(more keys are added; unknown values are null). ``estimator.flags`` comes with its
decoded ``flag_names``; ``sensors`` and ``vibration`` carry the SYS_STATUS and
VIBRATION figures beside their findings. A failure prints ``{"error": "..."}`` and exits 1.
"""

from __future__ import annotations

import argparse
import json
import math

from typing import TYPE_CHECKING, Any

from groundnav.commands.common import EXIT_FAILED, EXIT_OK, CommandFailed, add_link_options, connect, progress

if TYPE_CHECKING:
    from groundnav.link.monitor import LinkStats
    from groundnav.model.health import VehicleHealth
    from groundnav.model.telemetry import SensorStatus, VehicleSnapshot, VibrationState

#: Messages a complete snapshot wants; status waits up to --settle for them.
_WANTED = ("GLOBAL_POSITION_INT", "GPS_RAW_INT", "SYS_STATUS", "ESTIMATOR_STATUS", "EXTENDED_SYS_STATE",
           "MISSION_CURRENT")


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``status``."""
    parser = subparsers.add_parser(
        "status",
        help="print one snapshot of the vehicle's state and exit",
        description="Wait for the vehicle, collect its telemetry for a moment, print one snapshot, exit.",
    )
    parser.add_argument("--json", action="store_true", help="print only a JSON object on stdout")
    parser.add_argument("--settle", type=float, default=3.0, metavar="S",
                        help="wait up to S seconds for position, GPS, SYS_STATUS, ESTIMATOR_STATUS and "
                        "MISSION_CURRENT (default 3)")
    add_link_options(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Handler of ``groundnav status``; with ``--json`` a failure is ``{"error": ...}`` on stdout (exit 1)."""
    try:
        return _status(args)
    except (CommandFailed, TimeoutError) as exc:
        if not args.json:
            raise
        print(json.dumps({"error": str(exc)}))
        progress(f"groundnav status: {exc}")
        return EXIT_FAILED


def _status(args: argparse.Namespace) -> int:
    from groundnav.model.health import grade_vehicle

    with connect(args, log_name="status") as (station, sysid):
        snap = station.wait_for(sysid, lambda s: all(m in s.message_counts for m in _WANTED), args.settle)
        if snap is None:
            snap = station.snapshot(sysid)
            missing = [m for m in _WANTED if m not in snap.message_counts]
            progress(f"no {', '.join(missing)} within {args.settle:.0f} s; printing what arrived")
        health = grade_vehicle(snap, station.config.health)
        stats = station.link.stats(sysid)
    data = json_safe(status_dict(snap, health, stats))
    if args.json:
        print(json.dumps(data, allow_nan=False))
    else:
        print(format_status(data))
    return EXIT_OK


def status_dict(snap: VehicleSnapshot, health: VehicleHealth, stats: LinkStats | None) -> dict[str, Any]:
    """The ``status --json`` object from a snapshot, its health and the link stats."""
    gps = snap.gps
    estimator = health.estimator.to_dict()
    return {
        "sysid": snap.sysid,
        "mode": snap.mode,
        "armed": snap.armed,
        "signing": snap.signing,
        "landed_state": snap.landed_state_name,
        "lat_deg": snap.lat_deg,
        "lon_deg": snap.lon_deg,
        "alt_rel_m": snap.alt_rel_m,
        "alt_amsl_m": snap.alt_amsl_m,
        "heading_deg": snap.heading_deg,
        "groundspeed_mps": snap.groundspeed_mps,
        "battery": {
            "voltage_v": snap.battery.voltage_v,
            "remaining_pct": snap.battery.remaining_pct,
            "current_a": snap.battery.current_a,
        },
        "gps": {
            "fix_type": None if gps is None else gps.fix_type,
            "fix_name": None if gps is None else gps.fix_name,
            "satellites": None if gps is None else gps.satellites,
            "hdop": None if gps is None else gps.hdop,
        },
        "estimator": {
            **estimator,
            "flags": None if snap.estimator is None else snap.estimator.flags,
            "flag_names": None if snap.estimator is None else _bit_names(
                "ESTIMATOR_STATUS_FLAGS", snap.estimator.flags, "ESTIMATOR_"),
        },
        "sensors": {**health.sensors.to_dict(), **_sensors(snap.sensors)},
        "vibration": {**health.vibration.to_dict(), **_vibration(snap.vibration)},
        "estimators": {
            "components": [{"component": e.component, "name": e.name} for e in snap.estimates],
            "differences": [
                {"component": d.component, "name": d.name, "reference": d.reference, "horizontal_m": d.horizontal_m,
                 "vertical_m": d.vertical_m, "attitude_deg": d.attitude_deg}
                for d in health.differences
            ],
            **health.agreement.to_dict(),
        },
        "health_grade": health.grade.value,
        "mission": {
            "current_seq": snap.mission.current_seq,
            "total": snap.mission.total,
            "state": snap.mission.state_name,
            "last_reached_seq": snap.mission.last_reached_seq,
        },
        "home": None if snap.home_lat_deg is None else {
            "lat_deg": snap.home_lat_deg, "lon_deg": snap.home_lon_deg, "alt_amsl_m": snap.home_alt_amsl_m,
        },
        "link": None if stats is None else {
            "loss_pct": stats.loss_pct,
            "messages_received": stats.messages_received,
            "heartbeat_age_s": _finite_or_none(stats.heartbeat_age_s),
        },
        "statustext": [
            {"severity": t.severity_name, "text": t.text} for t in snap.statustexts[-10:]
        ],
    }


def _bit_names(enum: str, mask: int, prefix: str) -> list[str]:
    """The MAVLink names of the bits set in ``mask``, without ``prefix`` (ESTIMATOR_ATTITUDE -> ATTITUDE)."""
    from groundnav.link.messages import enum_name

    return [enum_name(enum, 1 << i).removeprefix(prefix) for i in range(32) if mask >> i & 1]


def _sensors(sensors: SensorStatus | None) -> dict[str, Any]:
    """SYS_STATUS: each present sensor by MAVLink name (ok / unhealthy / disabled), and the masks."""
    if sensors is None:
        return {"health": None, "present": None, "enabled": None, "healthy": None}
    prefix = "MAV_SYS_STATUS_"
    states = {}
    for i in range(32):
        bit = 1 << i
        if sensors.present & bit:
            state = "disabled" if not sensors.enabled & bit else "ok" if sensors.health & bit else "unhealthy"
            states[_bit_names("MAV_SYS_STATUS_SENSOR", bit, prefix)[0].removeprefix("SENSOR_")] = state
    return {"health": states, "present": sensors.present, "enabled": sensors.enabled, "healthy": sensors.health}


def _vibration(vibration: VibrationState | None) -> dict[str, Any]:
    """VIBRATION: levels per axis, m/s^2, and the accelerometers' clip counts."""
    if vibration is None:
        return {"vibration_mps2": None, "clipping": None}
    x, y, z = vibration.vibration_mps2
    return {"vibration_mps2": {"x": x, "y": y, "z": z}, "clipping": list(vibration.clipping)}


def _finite_or_none(value: float) -> float | None:
    return value if math.isfinite(value) else None


def json_safe(value: Any) -> Any:
    """`value` with every non-finite float replaced by None, so the output is strict JSON."""
    if isinstance(value, float):
        return _finite_or_none(value)
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, list):
        return [json_safe(v) for v in value]
    return value


def format_status(data: dict[str, Any]) -> str:
    """The human-readable form of `status_dict`."""

    def num(value: float | None, fmt: str, unit: str = "") -> str:
        return "?" if value is None else f"{value:{fmt}}{unit}"

    gps, bat, est = data["gps"], data["battery"], data["estimator"]
    lines = [
        f"vehicle {data['sysid']}: {data['mode'] or '?'}  {'ARMED' if data['armed'] else 'disarmed'}  "
        f"{data['landed_state']}  link {data.get('signing', 'UNSIGNED')}",
        f"position  {num(data['lat_deg'], '.7f')} {num(data['lon_deg'], '.7f')}  "
        f"alt {num(data['alt_rel_m'], '.1f', ' m')} rel / {num(data['alt_amsl_m'], '.1f', ' m')} AMSL",
        f"gps       {gps['fix_name'] or '?'}  {num(gps['satellites'], 'd')} sats",
        f"battery   {num(bat['voltage_v'], '.2f', ' V')}  {num(bat['remaining_pct'], '.0f', ' %')}",
        f"estimator {est['grade'].upper()}  "
        + "  ".join(f"{k} {v:.2f}" for k, v in sorted(est["ratios"].items())),
    ]
    if est["flag_names"] is not None:
        lines.append(f"  flags {est['flags']}: {' '.join(est['flag_names'])}")
    lines += [f"  - {f}" for f in est["findings"]]
    lines += [f"estimators: {f}" for f in data["estimators"]["findings"]]
    vib = data["vibration"]["vibration_mps2"]
    if vib is not None:
        lines.append(f"vibration x {vib['x']:.1f}  y {vib['y']:.1f}  z {vib['z']:.1f} m/s²  "
                     f"clipping {' '.join(map(str, data['vibration']['clipping']))}")
    for key in ("sensors", "vibration"):
        lines += [f"{key}: {f}" for f in data[key]["findings"]]
    mission = data["mission"]
    if mission["total"] is not None:
        lines.append(f"mission   item {mission['current_seq']} of {mission['total']}  {mission['state']}")
    if data["link"] is not None:
        lines.append(f"link      {data['link']['loss_pct']:.1f} % loss")
    return "\n".join(lines)
