"""Bounded work per peer: a request flood leaves heartbeat and telemetry on time (issue 21, item 5).

On the sans-IO endpoint with a fake clock: what matters is how much the vehicle
has to build and send per second, which is what a real flood turns into CPU.
"""

from tests.mavlink.harness import GCS, Harness, of_type
from vehicle_sim.autopilot.params import PARAMS
from vehicle_sim.mavlink.params import LIST_BURST, LIST_RATE_HZ
from vehicle_sim.mavlink.wire import Decoder, Encoder, mav

DURATION_S, TICK_S = 10.0, 0.02
TELEMETRY = ("ATTITUDE", "GLOBAL_POSITION_INT", "SYS_STATUS")


def _run(requests_per_tick: int, requesters: int = 1):
    """Everything the GCS link sent over DURATION_S, with a flood of PARAM_REQUEST_LIST."""
    h = Harness()
    clients = [Encoder(200 + i, 190) for i in range(requesters)]
    request = mav.MAVLink_param_request_list_message(1, 1)
    heard, times = [], []
    while h.now_s < DURATION_S - 1e-9:
        for i in range(requests_per_tick):
            client = clients[i % requesters]
            h.endpoint.receive(GCS, client.pack(request), h.now_s, peer=("10.0.0.9", 1000 + i % requesters))
        for msg in h.advance(TICK_S, TICK_S, link=GCS):
            heard.append(msg)
            times.append(h.now_s)
    return heard, times


def _heartbeat_gaps(heard, times):
    beats = [t for m, t in zip(heard, times) if m.get_type() == "HEARTBEAT"]
    return [b - a for a, b in zip(beats, beats[1:])], len(beats)


def test_400_param_request_lists_a_second_keep_heartbeat_and_telemetry_on_time():
    quiet, quiet_t = _run(0)
    flood, flood_t = _run(8, requesters=4)  # 8 per 20 ms = 400/s, from 4 ground stations
    gaps, beats = _heartbeat_gaps(flood, flood_t)
    assert beats >= DURATION_S - 1 and max(gaps) <= 1.0 + TICK_S + 1e-9
    for kind in TELEMETRY:
        assert len(of_type(flood, kind)) == len(of_type(quiet, kind)), kind
    values = len(of_type(flood, "PARAM_VALUE"))
    assert values <= LIST_RATE_HZ * DURATION_S + LIST_BURST  # was 400 x 74 = 29,600 a second
    assert len(flood) <= len(quiet) + LIST_RATE_HZ * DURATION_S + LIST_BURST


def test_a_list_goes_to_its_requester_alone_and_completes_at_the_link_rate():
    h = Harness()
    a, b = ("127.0.0.1", 40001), ("127.0.0.1", 40002)
    h.endpoint.receive(GCS, Encoder(255, 190).pack(mav.MAVLink_param_request_list_message(1, 1)), 0.0, peer=a)
    got_a, got_b, decoder = [], [], Decoder()
    t = 0.0
    while t < 1.0:
        for _, data, to in h.endpoint.drain_routed():
            (got_a if to == a else got_b).extend(decoder.decode_datagram(data))
        t += TICK_S
        h.endpoint.tick(t)
    values_a = of_type(got_a, "PARAM_VALUE")
    assert [m.param_index for m in values_a] == list(range(len(PARAMS)))
    assert of_type(got_b, "PARAM_VALUE") == []


def test_a_repeated_request_restarts_the_list_instead_of_adding_one():
    h = Harness()
    request = mav.MAVLink_param_request_list_message(1, 1)
    out = []
    for _ in range(50):
        out += h.send(request, GCS)
    out += h.advance(1.0, link=GCS)
    indices = [m.param_index for m in of_type(out, "PARAM_VALUE")]
    assert indices[-len(PARAMS):] == list(range(len(PARAMS)))
    assert len(indices) <= LIST_BURST + LIST_RATE_HZ * 1.0


def test_one_peers_command_flood_is_cut_to_its_budget_and_another_peer_is_still_answered():
    from vehicle_sim.mavlink.budget import MAX_PEERS, REQUEST_BURST, REQUEST_RATE_HZ

    h = Harness()
    flooder, gcs = Encoder(66, 1), Encoder(255, 190)
    ask = mav.MAVLink_command_long_message(1, 1, mav.MAV_CMD_REQUEST_MESSAGE, 0, 148, *[0.0] * 6)
    acks_flooder = acks_gcs = 0
    for i in range(1000):  # 1000 requests over one second
        h.now_s = i * 1e-3
        h.endpoint.receive(GCS, flooder.pack(ask), h.now_s, peer=("10.0.0.66", 5000))
        acks_flooder += len(of_type(h.collect(GCS, ("10.0.0.66", 5000)), "COMMAND_ACK"))
        if i % 100 == 0:
            h.endpoint.receive(GCS, gcs.pack(ask), h.now_s, peer=("127.0.0.1", 14550))
            acks_gcs += len(of_type(h.collect(GCS, ("127.0.0.1", 14550)), "COMMAND_ACK"))
    assert acks_flooder <= REQUEST_BURST + REQUEST_RATE_HZ * 1.0 + 1
    assert h.endpoint.stats.over_budget == 1000 - acks_flooder
    assert acks_gcs == 10
    for port in range(1000):  # one request from each of 1000 source ports: the table stays bounded
        h.endpoint.receive(GCS, gcs.pack(ask), 2.0, peer=("10.0.0.7", port))
    assert len(h.endpoint._budget) <= MAX_PEERS
