"""10,000 random, bit-flipped and well-framed-but-hostile frames: the vehicle keeps flying."""

import random
import struct

from tests.mavlink.harness import Harness, command_long, of_type, waypoint
from vehicle_sim.mavlink.px4_modes import Px4Mode
from vehicle_sim.mavlink.wire import mav

N_FRAMES = 10_000


def _framed(rng: random.Random, msg_id: int, payload: bytes, sysid: int) -> bytes:
    """A MAVLink 2 frame with a correct CRC around an arbitrary payload."""
    header = struct.pack("<BBBBBBBHB", 0xFD, len(payload), 0, 0, rng.randrange(256), sysid,
                         rng.randrange(256), msg_id & 0xFFFF, msg_id >> 16)  # fmt: skip
    crc = mav.x25crc(header[1:] + payload)
    crc.accumulate(bytes([mav.mavlink_map[msg_id].crc_extra]))
    return header + payload + struct.pack("<H", crc.crc)


def _hostile_frames(rng: random.Random, valid: list[bytes]):
    ids = list(mav.mavlink_map)
    for n in range(N_FRAMES):
        kind = n % 4
        if kind == 0:  # noise, sometimes starting with a magic byte
            data = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 300)))
            yield (b"\xfd" + data) if rng.random() < 0.5 else data
        elif kind == 1:  # a real frame with 1-3 bits flipped
            data = bytearray(rng.choice(valid))
            for _ in range(rng.randint(1, 3)):
                data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
            yield bytes(data)
        elif kind == 2:  # a real frame cut short
            data = rng.choice(valid)
            yield data[: rng.randrange(1, len(data))]
        else:  # CRC-valid frame of a random message with random field values
            msg_id = rng.choice(ids)
            size = mav.mavlink_map[msg_id].unpacker.size
            payload = bytes(rng.randrange(256) for _ in range(rng.randint(0, size)))
            yield _framed(rng, msg_id, payload, rng.choice([2, 245, 255, rng.randrange(256)]))


def test_ten_thousand_hostile_frames_are_dropped_and_the_vehicle_keeps_flying_and_answering():
    h = Harness()
    h.send(mav.MAVLink_mission_count_message(1, 1, 2, 0))
    h.send(waypoint(0, 0, 0, 10.0))
    h.send(waypoint(1, 400, 0, 10.0))
    h.send(command_long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1.0))
    h.send(command_long(mav.MAV_CMD_DO_SET_MODE, 1.0, 4.0, 4.0))
    h.advance(3.0)
    valid = [
        h.client.pack(command_long(mav.MAV_CMD_REQUEST_MESSAGE, 148.0)),
        h.client.pack(mav.MAVLink_param_request_read_message(1, 1, b"MIS_TAKEOFF_ALT", -1)),
        h.client.pack(mav.MAVLink_mission_request_int_message(1, 1, 0, 0)),
        h.client.pack(mav.MAVLink_ping_message(1, 2, 0, 0)),
        h.client.pack(mav.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3)),
    ]
    rng = random.Random(5)
    for i, data in enumerate(_hostile_frames(rng, valid)):
        h.endpoint.receive(i % 2, data, h.now_s)
        if i % 200 == 0:
            h.advance(0.02, link=None)
    h.collect(None)
    stats = h.endpoint.stats
    assert stats.handler_errors == 0 and stats.encode_errors == 0
    assert stats.frames_bad >= 4000
    assert stats.frames_ok >= 2500  # the CRC-valid hostile ones reached the handlers
    assert stats.wrong_target >= 100
    assert h.vehicle.armed and h.vehicle.mode is Px4Mode.AUTO_MISSION
    assert h.vehicle.mission()[1].x != 0 and len(h.vehicle.mission()) == 2
    pong = of_type(h.send(mav.MAVLink_ping_message(77, 9, 0, 0)), "PING")
    assert pong and pong[0].seq == 9
    ack = of_type(h.send(command_long(mav.MAV_CMD_REQUEST_MESSAGE, 148.0)), "COMMAND_ACK")
    assert ack and ack[0].result == mav.MAV_RESULT_ACCEPTED
    beats = of_type(h.advance(1.1), "HEARTBEAT")
    assert beats and beats[-1].base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
