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


def _send(port: int, stop: threading.Event) -> None:
    frames = _telemetry_frames()
    period_s = BURST / RATE_MSGS_PER_S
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


def _ingested(station) -> int:
    stats = station.link.stats(1)
    return 0 if stats is None else stats.messages_received
