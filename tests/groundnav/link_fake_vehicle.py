"""A scripted PX4-like vehicle on loopback UDP for the link, command and CLI tests.

It binds 127.0.0.1:0 (an ephemeral port, so parallel tests never collide); the
ground station connects with ``udpout:127.0.0.1:<port>`` and the vehicle answers
whoever last talked to it, as PX4 does. Heartbeats and a small telemetry set
stream from a thread; COMMAND_LONGs are answered from `command_results`
(optionally dropping the first few); mission messages go to an optional sans-IO
vehicle-side server.
"""

from __future__ import annotations

import socket
import threading
import time
from typing import Any

from groundnav.link import messages as mav

HOLD_CUSTOM_MODE = 4 << 16 | 3 << 24
SENSORS_OK = 0x1220FC2F


class FakeVehicle:
    """A vehicle double; use as a context manager."""

    def __init__(
        self,
        sysid: int = 1,
        heartbeat_hz: float = 10.0,
        telemetry: bool = True,
        command_results: dict[int, int] | None = None,
        drop_first_commands: int = 0,
        mission_server: Any = None,
        estimator_flags: int = 831,
        gps_test_ratio: float = 0.2,
        stream_home: bool = True,
        params: dict[str, float] | None = None,
        refusal_texts: dict[int, str] | None = None,
        greeting_text: str | None = None,
    ) -> None:
        self.sysid = sysid
        self.heartbeat_hz = heartbeat_hz
        self.telemetry = telemetry
        self.command_results = command_results or {}
        self.drop_first_commands = drop_first_commands
        self.mission_server = mission_server
        self.estimator_flags = estimator_flags
        self.gps_test_ratio = gps_test_ratio
        self.stream_home = stream_home
        self.params = params or {}
        self.refusal_texts = refusal_texts or {}
        self.greeting_text = greeting_text  # a STATUSTEXT sent when the ground station is first heard
        self.heartbeats_enabled = threading.Event()
        self.heartbeats_enabled.set()
        self.received: list[Any] = []
        self.commands_seen: list[Any] = []
        self.custom_mode = HOLD_CUSTOM_MODE
        self.armed = False
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind(("127.0.0.1", 0))
        self._sock.settimeout(0.01)
        self.port = self._sock.getsockname()[1]
        self._peer: tuple[str, int] | None = None
        self._encoder = mav.Encoder(sysid, 1)
        self._parser = mav.Parser()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    @property
    def url(self) -> str:
        """What the ground station passes to ``--connect``."""
        return f"udpout:127.0.0.1:{self.port}"

    def __enter__(self) -> FakeVehicle:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._sock.close()

    def send(self, msg: Any) -> None:
        """Send one message to the ground station (if one has talked to us)."""
        self.send_raw(self._encode(msg))

    def send_raw(self, data: bytes) -> None:
        """Send raw bytes (for corrupt-frame tests)."""
        if self._peer is not None:
            self._sock.sendto(data, self._peer)

    def _encode(self, msg: Any) -> bytes:
        with self._lock:
            return self._encoder.encode(msg)

    def heartbeat(self) -> Any:
        """The HEARTBEAT this vehicle sends now."""
        return mav.make("HEARTBEAT", type=2, autopilot=12, base_mode=1 | (128 if self.armed else 0),
                        custom_mode=self.custom_mode, system_status=4 if self.armed else 3, mavlink_version=3)

    def home_position(self) -> Any:
        """HOME_POSITION at 488 m AMSL."""
        return mav.make("HOME_POSITION", latitude=473977419, longitude=85455938, altitude=488000, x=0.0, y=0.0,
                        z=0.0, q=[1.0, 0.0, 0.0, 0.0], approach_x=0.0, approach_y=0.0, approach_z=0.0)

    def _telemetry(self) -> list[Any]:
        extra = [self.home_position()] if self.stream_home else []
        if self.mission_server is not None:
            extra.append(self.mission_server.mission_current())
        else:
            extra.append(mav.make("MISSION_CURRENT", seq=0, total=65535, mission_state=1, mission_mode=0))
        return extra + [
            mav.make("GLOBAL_POSITION_INT", time_boot_ms=1000, lat=473977419, lon=85455938, alt=493500,
                     relative_alt=5500, vx=120, vy=-40, vz=10, hdg=9000),
            mav.make("GPS_RAW_INT", time_usec=1, fix_type=3, lat=473977419, lon=85455938, alt=493000, eph=80,
                     epv=120, vel=110, cog=9000, satellites_visible=14),
            mav.make("SYS_STATUS", onboard_control_sensors_present=SENSORS_OK,
                     onboard_control_sensors_enabled=SENSORS_OK, onboard_control_sensors_health=SENSORS_OK,
                     load=250, voltage_battery=16100, current_battery=900, battery_remaining=76, drop_rate_comm=0,
                     errors_comm=0, errors_count1=0, errors_count2=0, errors_count3=0, errors_count4=0),
            mav.make("ESTIMATOR_STATUS", time_usec=1, flags=self.estimator_flags, vel_ratio=0.1,
                     pos_horiz_ratio=0.2, pos_vert_ratio=0.1, mag_ratio=0.05, hagl_ratio=0.0, tas_ratio=0.0,
                     pos_horiz_accuracy=0.4, pos_vert_accuracy=0.6),
            mav.make("NAMED_VALUE_FLOAT", time_boot_ms=1000, name="gps_p_tr", value=self.gps_test_ratio),
            mav.make("EXTENDED_SYS_STATE", vtol_state=0, landed_state=1),
            mav.make("VIBRATION", time_usec=1, vibration_x=3.5, vibration_y=4.0, vibration_z=6.5,
                     clipping_0=0, clipping_1=2, clipping_2=0),
        ]

    def _run(self) -> None:
        next_hb = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= next_hb:
                next_hb = now + 1.0 / self.heartbeat_hz
                if self.heartbeats_enabled.is_set():
                    self.send(self.heartbeat())
                    if self.telemetry:
                        for msg in self._telemetry():
                            self.send(msg)
            if self.mission_server is not None:
                for out in self.mission_server.on_tick(now):
                    self.send(out)
            try:
                data, addr = self._sock.recvfrom(65535)
            except (TimeoutError, OSError):
                continue
            self._peer = addr
            for msg in self._parser.feed(data):
                self.received.append(msg)
                self._handle(msg, time.monotonic())

    def _handle(self, msg: Any, now: float) -> None:
        kind = msg.get_type()
        if kind == "HEARTBEAT" and self.greeting_text is not None:
            self.send(mav.make("STATUSTEXT", severity=6, text=self.greeting_text))
            self.greeting_text = None
        if kind == "COMMAND_LONG" and msg.target_system == self.sysid:
            self.commands_seen.append(msg)
            if len(self.commands_seen) <= self.drop_first_commands:
                return
            result = self.command_results.get(msg.command, 0)
            if result == 0:
                self._apply(msg)
            self.send(mav.make("COMMAND_ACK", command=msg.command, result=result, progress=0, result_param2=0,
                               target_system=msg.get_srcSystem(), target_component=msg.get_srcComponent()))
            if result != 0 and msg.command in self.refusal_texts:
                self.send(mav.make("STATUSTEXT", severity=4, text=self.refusal_texts[msg.command]))
        elif kind == "PARAM_REQUEST_READ" and msg.target_system == self.sysid:
            name = msg.param_id.decode() if isinstance(msg.param_id, bytes) else msg.param_id
            if name in self.params:
                self.send(mav.make("PARAM_VALUE", param_id=name, param_value=self.params[name], param_type=9,
                                   param_count=len(self.params), param_index=list(self.params).index(name)))
        elif kind.startswith("MISSION_") and self.mission_server is not None:
            for out in self.mission_server.on_message(msg, now):
                self.send(out)

    def _apply(self, msg: Any) -> None:
        if msg.command == 400:
            self.armed = msg.param1 == 1.0
        elif msg.command == 176:
            self.custom_mode = int(msg.param2) << 16 | int(msg.param3) << 24
        elif msg.command == 512 and msg.param1 == 242:
            self.send(self.home_position())
            return
        self.send(self.heartbeat())
