"""Bench provider for `vehicle-sim bench`: what the MAVLink endpoint costs.

``mavlink_cpu_fraction``: CPU seconds the endpoint spends per wall second
serving both links at their default stream rates (snapshots from the real
closed loop, encoding, scheduling), ticked at 200 Hz as the runner does; the
simulation itself is not stepped, so this is the MAVLink side alone.

``mavlink_decode_frames_per_s``: frames per second through the receive path
(decode, address check, dispatch) for a mix of valid requests and corrupt
frames.
"""

from __future__ import annotations

import time

#: Wall seconds of endpoint ticks timed per repeat (on a fake clock).
BENCH_WALL_S = 2.0
TICK_S = 0.005
N_FRAMES = 2000


def measure() -> dict[str, float]:
    """One repeat: build the closed loop, then time ticks and received frames."""
    from vehicle_sim.flight_vehicle import FlightVehicle
    from vehicle_sim.mavlink.endpoint import Endpoint
    from vehicle_sim.mavlink.streams import LinkKind
    from vehicle_sim.mavlink.wire import Encoder, mav
    from vehicle_sim.simulate import Simulation

    wall = [0.0]
    vehicle = FlightVehicle(Simulation(seed=0), wall_clock=lambda: wall[0])
    while vehicle.t_s < 2.0:  # past the first fix, so every stream has data
        vehicle.step()
    endpoint = Endpoint(vehicle, [LinkKind.API, LinkKind.GCS])
    n_ticks = int(round(BENCH_WALL_S / TICK_S))
    t0 = time.process_time()
    for _ in range(n_ticks):
        wall[0] += TICK_S
        endpoint.tick(wall[0])
        endpoint.drain()
    tick_cpu_s = time.process_time() - t0

    client = Encoder(245, 190)
    good = [
        client.pack(mav.MAVLink_param_request_read_message(1, 1, b"MIS_TAKEOFF_ALT", -1)),
        client.pack(mav.MAVLink_ping_message(1, 2, 0, 0)),
        client.pack(mav.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3)),
    ]
    frames = [good[i % 3] if i % 2 else good[i % 3][:-1] + b"\x00" for i in range(N_FRAMES)]
    t0 = time.perf_counter()
    for frame in frames:
        endpoint.receive(0, frame, wall[0])
    endpoint.drain()
    decode_s = time.perf_counter() - t0
    return {
        "mavlink_cpu_fraction": tick_cpu_s / BENCH_WALL_S,
        "mavlink_decode_frames_per_s": N_FRAMES / decode_s,
    }
