"""One mission transfer at a time, with a named partner (issue 21, items 1-2)."""

from tests.mavlink.harness import API, GCS, Harness, of_type, waypoint
from vehicle_sim.mavlink.mission import TIMEOUT_S
from vehicle_sim.mavlink.wire import Encoder, mav

COUNT = mav.MAVLink_mission_count_message
ACK = "MISSION_ACK"
REQ = "MISSION_REQUEST_INT"
A_PEER, B_PEER = ("127.0.0.1", 40001), ("127.0.0.1", 40002)


def _items(n: int, east_m: float) -> list:
    return [waypoint(i, 10.0 * i, east_m) for i in range(n)]


def _texts(msgs) -> list[str]:
    return [t.text for t in of_type(msgs, "STATUSTEXT")]


class Client:
    """A ground station on one link and transport peer, with its own ids."""

    def __init__(self, h: Harness, peer, ids=(255, 190), link=GCS) -> None:
        self.h, self.peer, self.link = h, peer, link
        self.encoder = Encoder(*ids)

    def send(self, msg) -> list:
        return self.h.send_bytes(self.encoder.pack(msg), self.link, self.peer)

    def upload(self, items) -> int:
        """Answer every request to the end; the final MISSION_ACK type."""
        out = self.send(COUNT(1, 1, len(items), 0))
        for _ in range(len(items) + 1):
            if of_type(out, ACK):
                return of_type(out, ACK)[0].type
            (req,) = of_type(out, REQ)
            out = self.send(items[req.seq])
        raise AssertionError("no MISSION_ACK")


def test_same_ids_on_two_peers_are_two_partners_and_requests_go_to_the_partner_alone():
    h = Harness()
    a, b = Client(h, A_PEER), Client(h, B_PEER)
    items_a, items_b = _items(4, 0.0), _items(4, 50.0)
    (req,) = of_type(a.send(COUNT(1, 1, 4, 0)), REQ)
    out = a.send(items_a[0])
    refusal = b.send(COUNT(1, 1, 4, 0))
    assert [m.type for m in of_type(refusal, ACK)] == [mav.MAV_MISSION_DENIED]
    assert _texts(refusal) == ["mission transfer in progress"]
    assert of_type(refusal, REQ) == []  # a's next request did not reach b
    assert of_type(b.send(items_b[1]), ACK)[0].type == mav.MAV_MISSION_DENIED
    for seq in (1, 2, 3):
        out = a.send(items_a[seq])
    assert of_type(out, ACK)[0].type == mav.MAV_MISSION_ACCEPTED
    assert [i.y for i in h.vehicle.mission()] == [m.y for m in items_a]


def test_a_repeated_bare_count_locks_nobody_out():
    """One MISSION_COUNT every 4 s, never followed by items (the lockout of item 2)."""
    for offset_s in (0.0, 0.1, 1.0, 3.9):
        h = Harness()
        locker = Client(h, A_PEER, ids=(66, 1))
        gcs = Client(h, B_PEER)
        for _ in range(3):
            locker.send(COUNT(1, 1, 20, 0))
            h.advance(4.0, link=None)
        locker.send(COUNT(1, 1, 20, 0))
        h.advance(offset_s, link=None)
        items = _items(5, 20.0)
        assert gcs.upload(items) == mav.MAV_MISSION_ACCEPTED, offset_s
        assert [i.y for i in h.vehicle.mission()] == [m.y for m in items]
        assert of_type(locker.send(COUNT(1, 1, 20, 0)), REQ)  # and the service is free again


def test_a_bare_count_is_taken_over_and_its_client_told_why():
    h = Harness()
    a, b = Client(h, A_PEER, ids=(66, 1)), Client(h, B_PEER)
    items = _items(3, 0.0)
    a.send(COUNT(1, 1, 3, 0))
    h.endpoint.receive(GCS, b.encoder.pack(COUNT(1, 1, 3, 0)), h.now_s, peer=B_PEER)
    told_a = h.collect(GCS, A_PEER)
    assert [m.type for m in of_type(told_a, ACK)] == [mav.MAV_MISSION_OPERATION_CANCELLED]
    assert _texts(told_a) == ["mission transfer in progress"]
    assert of_type(told_a, REQ) == []
    assert of_type(a.send(items[0]), ACK)[0].type == mav.MAV_MISSION_DENIED
    assert [r.seq for r in of_type(b.send(items[0]), REQ)] == [1]


def test_an_abandoned_transfer_times_out_on_the_wall_clock_and_frees_the_service():
    h = Harness()
    a, b = Client(h, A_PEER), Client(h, B_PEER, ids=(254, 190))
    a.send(COUNT(1, 1, 4, 0))
    a.send(_items(4, 0.0)[0])
    h.advance(TIMEOUT_S - 0.1, link=None)
    assert of_type(b.send(COUNT(1, 1, 2, 0)), ACK)[0].type == mav.MAV_MISSION_DENIED
    timed_out = h.advance(0.2, link=None)
    assert "Mission upload timeout" in _texts(timed_out)
    assert b.upload(_items(2, 5.0)) == mav.MAV_MISSION_ACCEPTED
    assert len(h.vehicle.mission()) == 2


def test_a_new_count_from_the_partner_restarts_its_upload():
    h = Harness()
    a = Client(h, A_PEER)
    first = _items(4, 0.0)
    a.send(COUNT(1, 1, 4, 0))
    a.send(first[0])
    a.send(first[1])
    assert a.upload(_items(2, 7.0)) == mav.MAV_MISSION_ACCEPTED
    assert [i.y for i in h.vehicle.mission()] == [m.y for m in _items(2, 7.0)]


def test_a_download_in_progress_holds_the_service_against_an_upload():
    h = Harness()
    a, b = Client(h, A_PEER), Client(h, B_PEER, ids=(254, 190))
    assert b.upload(_items(3, 0.0)) == mav.MAV_MISSION_ACCEPTED
    (count,) = of_type(a.send(mav.MAVLink_mission_request_list_message(1, 1, 0)), "MISSION_COUNT")
    assert count.count == 3
    assert of_type(a.send(mav.MAVLink_mission_request_int_message(1, 1, 0, 0)), "MISSION_ITEM_INT")
    assert of_type(b.send(COUNT(1, 1, 2, 0)), ACK)[0].type == mav.MAV_MISSION_DENIED
    assert of_type(b.send(mav.MAVLink_mission_clear_all_message(1, 1, 0)), ACK)[0].type == mav.MAV_MISSION_DENIED
    a.send(mav.MAVLink_mission_ack_message(1, 1, mav.MAV_MISSION_ACCEPTED, 0))
    assert of_type(b.send(mav.MAVLink_mission_clear_all_message(1, 1, 0)), ACK)[0].type == mav.MAV_MISSION_ACCEPTED


def test_the_api_link_and_the_gcs_link_are_different_partners():
    h = Harness()
    api, gcs = Client(h, None, link=API), Client(h, None, link=GCS)
    api.send(COUNT(1, 1, 2, 0))
    api.send(_items(2, 0.0)[0])
    assert of_type(gcs.send(COUNT(1, 1, 2, 0)), ACK)[0].type == mav.MAV_MISSION_DENIED
