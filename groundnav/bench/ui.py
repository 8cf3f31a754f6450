"""The TUI under a telemetry flood: refresh rate and input latency at 2,000 messages/s.

A sender thread streams a PX4-like mix (attitude-heavy, innovations, positions, a 1 Hz
heartbeat) over loopback UDP to a real `Station`; the app runs headless with a
`LiveSession` on it for a few seconds. Figures:

- ``ui_refresh_hz``: polls of the telemetry model per second (target >= 10);
- ``ui_attitude_repaint_hz``: render calls of the attitude indicator (new data every
  poll) per second of fly screen shown; at or above the poll rate means every poll
  reached the screen, not just the model (switches and layout passes add a few);
- ``ui_input_latency_ms_p50`` / ``_max``: from a key event entering the app (F3/F1,
  switching between the fly and health screens, the two busiest) to the switch having
  happened, over a series of presses (target < 100);
- ``ui_telemetry_msgs_per_s``: the rate the station actually ingested meanwhile;
- ``ui_process_cpu_pct``: CPU the whole process (link thread + UI) used, % of one core:
  on a shared machine a refresh below 10 Hz with this well under 100 % means the
  process was starved, not slow.

`measure_ui_idle` gives ``ui_idle_cpu_fraction``: the CPU the whole process (link thread
and UI) uses, as a fraction of one core, while the fly screen shows a vehicle sitting on
the ground and streaming at PX4's default rates (about 60 messages/s of unchanging values):
a ground station left open must not cost a core (target < 0.05).
"""

from __future__ import annotations

import asyncio
import socket
import statistics
import threading
import time

#: Offered telemetry rate, messages per second.
RATE_MSGS_PER_S = 2000
#: Messages sent per burst (one burst every BURST / RATE seconds).
BURST = 20
RUN_S = 3.0
KEY_PRESSES = 15


def _telemetry_frames() -> list[bytes]:
    """One second's cycle of encoded frames from vehicle 1/1."""
    from groundnav.link import messages as mav

    heartbeat = mav.make("HEARTBEAT", type=2, autopilot=12, base_mode=157, custom_mode=67371008,
                         system_status=4, mavlink_version=3)
    mix = [
        mav.make("GLOBAL_POSITION_INT", time_boot_ms=1, lat=320600000, lon=1187900000, alt=19000, relative_alt=5000,
                 vx=100, vy=-50, vz=0, hdg=9000),
        mav.make("NAMED_VALUE_FLOAT", time_boot_ms=1, name="gps_p_inn", value=0.3),
        mav.make("NAMED_VALUE_FLOAT", time_boot_ms=1, name="gps_p_tr", value=0.2),
        mav.make("VFR_HUD", airspeed=0.0, groundspeed=2.0, heading=90, throttle=50, alt=19.0, climb=0.0),
        mav.make("ESTIMATOR_STATUS", time_usec=1, flags=831, vel_ratio=0.1, pos_horiz_ratio=0.2, pos_vert_ratio=0.1,
                 mag_ratio=0.3, hagl_ratio=0.0, tas_ratio=0.0, pos_horiz_accuracy=0.5, pos_vert_accuracy=0.8),
        mav.make("HOME_POSITION", latitude=320600000, longitude=1187900000, altitude=14000, x=0, y=0, z=0,
                 q=[1, 0, 0, 0], approach_x=0, approach_y=0, approach_z=0),
    ]
    encoder = mav.Encoder(1, 1)
    frames = [encoder.encode(heartbeat)]
    for i in range(RATE_MSGS_PER_S - 1):
        if i % 2:  # half the stream is ATTITUDE, turning slowly so every poll has new values
            msg = mav.make("ATTITUDE", time_boot_ms=i, roll=0.05, pitch=-0.02, yaw=-3.0 + 6.0 * i / RATE_MSGS_PER_S,
                           rollspeed=0.0, pitchspeed=0.0, yawspeed=0.0)
        else:
            msg = mix[(i // 2) % len(mix)]
        frames.append(encoder.encode(msg))
    return frames


#: The idle measurement: settle first (layout, first plots), then measure this long, s.
IDLE_SETTLE_S = 1.5
IDLE_RUN_S = 4.0


def _idle_frames(seconds: int = 10) -> list[bytes]:
    """A disarmed vehicle on the ground at PX4's default stream rates (~65 msg/s), `seconds` of it.

    The values carry the noise a real estimator shows at rest (attitude to a few hundredths of
    a degree, height to centimetres, innovations and test ratios jittering): what changes on
    screen is what a person would see change.
    """
    import random

    from groundnav.link import messages as mav

    rng = random.Random(0)

    def jitter(scale: float) -> float:
        return rng.gauss(0.0, scale)

    def second() -> list:
        msgs = [mav.make("HEARTBEAT", type=2, autopilot=12, base_mode=29, custom_mode=50593792, system_status=3, mavlink_version=3)]
        msgs += [mav.make("ATTITUDE", time_boot_ms=1, roll=0.01 + jitter(3e-4), pitch=-0.02 + jitter(3e-4), yaw=1.5 + jitter(3e-4),
                          rollspeed=jitter(1e-3), pitchspeed=jitter(1e-3), yawspeed=jitter(1e-3)) for _ in range(20)]
        msgs += [mav.make("GLOBAL_POSITION_INT", time_boot_ms=1, lat=320600000 + int(jitter(3)), lon=1187900000 + int(jitter(3)),
                          alt=14000 + int(jitter(20)), relative_alt=int(jitter(20)), vx=int(jitter(2)), vy=int(jitter(2)),
                          vz=int(jitter(2)), hdg=8594) for _ in range(5)]
        msgs += [mav.make("VFR_HUD", airspeed=0.0, groundspeed=abs(jitter(0.02)), heading=86, throttle=0, alt=14.0 + jitter(0.02),
                          climb=jitter(0.02)) for _ in range(4)]
        msgs += [mav.make("GPS_RAW_INT", time_usec=1, fix_type=3, lat=320600000, lon=1187900000, alt=14000, eph=80, epv=120,
                          vel=0, cog=0, satellites_visible=14) for _ in range(5)]
        msgs += [mav.make("SYS_STATUS", onboard_control_sensors_present=0x2020FF, onboard_control_sensors_enabled=0x2020FF,
                          onboard_control_sensors_health=0x2020FF, load=300, voltage_battery=16100, current_battery=100,
                          battery_remaining=76, drop_rate_comm=0, errors_comm=0, errors_count1=0, errors_count2=0,
                          errors_count3=0, errors_count4=0)]
        msgs += [mav.make("ESTIMATOR_STATUS", time_usec=1, flags=831, vel_ratio=0.1 + jitter(0.01), pos_horiz_ratio=0.2 + jitter(0.01),
                          pos_vert_ratio=0.1 + jitter(0.01), mag_ratio=0.3 + jitter(0.01), hagl_ratio=0.0, tas_ratio=0.0,
                          pos_horiz_accuracy=0.5, pos_vert_accuracy=0.8) for _ in range(2)]
        for _ in range(10):
            msgs.append(mav.make("NAMED_VALUE_FLOAT", time_boot_ms=1, name="gps_p_tr", value=0.2 + jitter(0.02)))
            msgs.append(mav.make("NAMED_VALUE_FLOAT", time_boot_ms=1, name="gps_p_inn", value=jitter(0.1)))
        msgs.append(mav.make("EXTENDED_SYS_STATE", vtol_state=0, landed_state=1))
        msgs.append(mav.make("HOME_POSITION", latitude=320600000, longitude=1187900000, altitude=14000, x=0, y=0, z=0,
                             q=[1, 0, 0, 0], approach_x=0, approach_y=0, approach_z=0))
        return msgs

    encoder = mav.Encoder(1, 1)
    return [encoder.encode(msg) for _ in range(seconds) for msg in second()]


def _send(port: int, stop: threading.Event, frames: list[bytes] | None = None, rate_msgs_per_s: float = RATE_MSGS_PER_S) -> None:
    frames = frames or _telemetry_frames()
    period_s = BURST / rate_msgs_per_s
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        i = 0
        next_s = time.monotonic()
        while not stop.is_set():
            for _ in range(BURST):
                sock.sendto(frames[i % len(frames)], ("127.0.0.1", port))
                i += 1
            next_s += period_s
            delay = next_s - time.monotonic()
            if delay > 0:
                time.sleep(delay)


async def _drive(app, run_s: float) -> dict[str, float]:
    from textual import events

    from groundnav.ui.widgets.attitude import AttitudeIndicator

    async with app.run_test(size=(120, 40)) as pilot:
        await pilot.pause(0.5)
        attitude = app.query_one(AttitudeIndicator)
        paints = []
        render = attitude.render
        attitude.render = lambda: (paints.append(time.perf_counter()), render())[1]  # count real repaints
        polls0, t0 = app.polls, time.perf_counter()
        on_fly_since, fly_s = t0, 0.0  # the app starts on the fly screen
        latencies_ms = []
        gap_s = run_s / (KEY_PRESSES + 1)
        for i in range(KEY_PRESSES):
            await asyncio.sleep(gap_s)
            key_name, target = ("f3", "health") if i % 2 == 0 else ("f1", "fly")
            sent = time.perf_counter()
            key = events.Key(key_name, None)
            key.set_sender(app)
            app._driver.send_message(key)  # the path a terminal key takes (as Pilot.press does)
            while app.switcher.current != target and time.perf_counter() - sent < 2.0:
                await asyncio.sleep(0.001)
            latencies_ms.append((time.perf_counter() - sent) * 1e3)
            if target == "health":
                fly_s += sent - on_fly_since
            else:
                on_fly_since = sent
        elapsed = time.perf_counter() - t0
        if app.switcher.current == "fly":
            fly_s += time.perf_counter() - on_fly_since
        refresh_hz = (app.polls - polls0 - KEY_PRESSES) / elapsed  # each switch adds one immediate poll
    return {
        "ui_refresh_hz": refresh_hz,
        "ui_attitude_repaint_hz": len(paints) / fly_s,
        "ui_input_latency_ms_p50": statistics.median(latencies_ms),
        "ui_input_latency_ms_max": max(latencies_ms),
    }


def measure_ui_responsiveness() -> dict[str, float]:
    """One repeat: the headless app on a 2,000 msg/s loopback stream for a few seconds."""
    from groundnav.config import load_config, with_overrides
    from groundnav.demo import free_udp_port
    from groundnav.station import Station
    from groundnav.ui.app import GroundnavApp
    from groundnav.ui.live import LiveSession

    port = free_udp_port()
    config = with_overrides(load_config(None), link={"url": f"udpin:127.0.0.1:{port}"}, log={"enabled": False})
    station = Station.open(config, log_name="bench")
    stop = threading.Event()
    sender = threading.Thread(target=_send, args=(port, stop), daemon=True)
    sender.start()
    app = GroundnavApp(session=LiveSession(station))
    try:
        count0 = _ingested(station)
        t0, cpu0 = time.perf_counter(), time.process_time()
        figures = asyncio.run(_drive(app, RUN_S))
        wall_s = time.perf_counter() - t0
        figures["ui_telemetry_msgs_per_s"] = (_ingested(station) - count0) / wall_s
        figures["ui_process_cpu_pct"] = (time.process_time() - cpu0) / wall_s * 100.0
    finally:
        stop.set()
        sender.join(timeout=2.0)
        app.session.close()
    return figures


async def _idle(app) -> float:
    """CPU fraction of one core over IDLE_RUN_S of the fly screen, after IDLE_SETTLE_S to settle."""
    async with app.run_test(size=(120, 40)) as pilot:
        await pilot.pause(IDLE_SETTLE_S)
        t0, cpu0 = time.perf_counter(), time.process_time()
        await asyncio.sleep(IDLE_RUN_S)
        return (time.process_time() - cpu0) / (time.perf_counter() - t0)


def measure_ui_idle() -> dict[str, float]:
    """One repeat: the headless app on a vehicle idling on the ground (PX4 default rates)."""
    from groundnav.config import load_config, with_overrides
    from groundnav.demo import free_udp_port
    from groundnav.station import Station
    from groundnav.ui.app import GroundnavApp
    from groundnav.ui.live import LiveSession

    port = free_udp_port()
    config = with_overrides(load_config(None), link={"url": f"udpin:127.0.0.1:{port}"}, log={"enabled": False})
    station = Station.open(config, log_name="bench")
    stop = threading.Event()
    frames = _idle_frames(10)
    sender = threading.Thread(target=_send, args=(port, stop, frames, len(frames) / 10.0), daemon=True)
    sender.start()
    app = GroundnavApp(session=LiveSession(station))
    try:
        fraction = asyncio.run(_idle(app))
    finally:
        stop.set()
        sender.join(timeout=2.0)
        app.session.close()
    return {"ui_idle_cpu_fraction": fraction}


def _ingested(station) -> int:
    stats = station.link.stats(1)
    return 0 if stats is None else stats.messages_received
