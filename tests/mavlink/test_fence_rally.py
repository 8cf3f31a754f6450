"""Geofence and rally transfers, vehicle side (issue 17): stored, returned, cleared, atomic."""

import pytest

from tests.mavlink.harness import GCS, Harness, of_type, waypoint
from tests.mavlink.test_mission_partner import A_PEER, B_PEER, Client
from vehicle_sim.mavlink.wire import mav

COUNT = mav.MAVLink_mission_count_message
FENCE, RALLY = mav.MAV_MISSION_TYPE_FENCE, mav.MAV_MISSION_TYPE_RALLY
ACK, REQ = "MISSION_ACK", "MISSION_REQUEST_INT"


def fence_polygon(corners_ne, inclusion=True, first_seq=0):
    """A fence polygon's vertex items, MISSION_TYPE_FENCE, frame GLOBAL (as QGC sends them)."""
    cmd = 5001 if inclusion else 5002
    return [
        waypoint(first_seq + i, n, e, 0.0, frame=0, command=cmd, param1=float(len(corners_ne)),
                 param2=0.0, param3=0.0, param4=0.0, z=0.0, current=0, mission_type=FENCE)
        for i, (n, e) in enumerate(corners_ne)
    ]  # fmt: skip


def fence_circle(seq, n, e, radius_m, inclusion=True):
    return waypoint(seq, n, e, 0.0, frame=0, command=5003 if inclusion else 5004, param1=radius_m,
                    param2=0.0, param3=0.0, param4=0.0, z=0.0, current=0, mission_type=FENCE)  # fmt: skip


def rally_point(seq, n, e, alt_m=10.0):
    return waypoint(seq, n, e, alt_m, frame=3, command=5100, param1=0.0, param2=0.0, param3=0.0,
                    param4=0.0, current=0, mission_type=RALLY)  # fmt: skip


SQUARE = [(-50, -50), (-50, 50), (50, 50), (50, -50)]


def upload(h, items, kind, link=GCS):
    out = h.send(COUNT(1, 1, len(items), kind), link)
    for _ in range(len(items) + 1):
        acks = of_type(out, ACK)
        if acks:
            return acks[0]
        (req,) = of_type(out, REQ)
        assert req.mission_type == kind
        out = h.send(items[req.seq], link)
    raise AssertionError("no MISSION_ACK")


def download(h, kind, link=GCS):
    (count,) = of_type(h.send(mav.MAVLink_mission_request_list_message(1, 1, kind), link), "MISSION_COUNT")
    assert count.mission_type == kind
    items = []
    for seq in range(count.count):
        (item,) = of_type(h.send(mav.MAVLink_mission_request_int_message(1, 1, seq, kind), link), "MISSION_ITEM_INT")
        assert item.mission_type == kind
        items.append(item)
    h.send(mav.MAVLink_mission_ack_message(1, 1, 0, kind), link)
    return items


FIELDS = ("seq", "frame", "command", "param1", "param2", "param3", "param4", "x", "y", "z")


def same(a, b):
    return all(getattr(a, f) == getattr(b, f) for f in FIELDS)


def test_fence_and_rally_are_stored_returned_field_by_field_and_beside_the_mission():
    h = Harness()
    fence = fence_polygon(SQUARE) + fence_polygon([(0, 0), (0, 10), (10, 5)], False, 4) + [fence_circle(7, 5, 5, 80.0)]
    rally = [rally_point(0, 20, 20, 15.0), rally_point(1, -30, 10)]
    assert upload(h, fence, FENCE).type == mav.MAV_MISSION_ACCEPTED
    assert upload(h, rally, RALLY).type == mav.MAV_MISSION_ACCEPTED
    assert h.vehicle.mission() == ()
    back_fence, back_rally = download(h, FENCE), download(h, RALLY)
    assert len(back_fence) == 8 and all(same(a, b) for a, b in zip(back_fence, fence))
    assert len(back_rally) == 2 and all(same(a, b) for a, b in zip(back_rally, rally))
    (count,) = of_type(h.send(mav.MAVLink_mission_request_list_message(1, 1, 0), GCS), "MISSION_COUNT")
    assert count.count == 0  # the mission list is its own


@pytest.mark.parametrize(
    ("items", "code", "why"),
    [
        (fence_polygon(SQUARE)[:3] + [fence_circle(3, 0, 0, 10.0)], mav.MAV_MISSION_INVALID_PARAM1, "4 vertices"),
        (fence_polygon(SQUARE[:2]), mav.MAV_MISSION_INVALID_PARAM1, "polygon of 2.0"),
        ([fence_circle(0, 0, 0, -5.0)], mav.MAV_MISSION_INVALID_PARAM1, "radius -5.0"),
        ([fence_circle(0, 0, 0, 5.0, True)] + [rally_point(1, 0, 0)], mav.MAV_MISSION_UNSUPPORTED, "not a fence item"),
    ],
)
def test_a_bad_fence_upload_is_refused_with_the_reason_and_leaves_the_old_one(items, code, why):
    h = Harness()
    old = fence_polygon(SQUARE)
    upload(h, old, FENCE)
    items = [m for m in items]
    for m in items:
        m.mission_type = FENCE
    h.send(COUNT(1, 1, len(items), FENCE), GCS)
    out = []
    for m in items:
        out = h.send(m, GCS)
    (ack,) = of_type(out, ACK)
    assert ack.type == code and ack.mission_type == FENCE
    text = "".join(t.text for t in of_type(out, "STATUSTEXT"))  # a long line comes in chunks
    assert text.startswith("Fence rejected") and why in text
    assert all(same(a, b) for a, b in zip(download(h, FENCE), old))


def test_a_bad_rally_point_is_refused_and_the_old_ones_stay():
    h = Harness()
    upload(h, [rally_point(0, 20, 20)], RALLY)
    bad = rally_point(0, 0, 0)
    bad.command = 16
    ack = upload(h, [bad], RALLY)
    assert ack.type == mav.MAV_MISSION_UNSUPPORTED
    assert [m.command for m in download(h, RALLY)] == [5100]


def test_clear_of_one_type_leaves_the_others_and_clear_all_clears_every_list():
    h = Harness()
    upload(h, [waypoint(0, 10, 10)], 0)
    upload(h, fence_polygon(SQUARE), FENCE)
    upload(h, [rally_point(0, 20, 20)], RALLY)
    (ack,) = of_type(h.send(mav.MAVLink_mission_clear_all_message(1, 1, FENCE), GCS), ACK)
    assert ack.type == mav.MAV_MISSION_ACCEPTED and ack.mission_type == FENCE
    assert download(h, FENCE) == [] and len(download(h, RALLY)) == 1 and len(h.vehicle.mission()) == 1
    (ack,) = of_type(h.send(mav.MAVLink_mission_clear_all_message(1, 1, mav.MAV_MISSION_TYPE_ALL), GCS), ACK)
    assert ack.type == mav.MAV_MISSION_ACCEPTED
    assert download(h, RALLY) == [] and h.vehicle.mission() == ()


def test_an_empty_upload_clears_and_an_unknown_type_is_unsupported():
    h = Harness()
    upload(h, [rally_point(0, 20, 20)], RALLY)
    assert upload(h, [], RALLY).type == mav.MAV_MISSION_ACCEPTED and download(h, RALLY) == []
    (ack,) = of_type(h.send(COUNT(1, 1, 2, 7), GCS), ACK)
    assert ack.type == mav.MAV_MISSION_UNSUPPORTED
    assert upload(h, [rally_point(i, i, 0) for i in range(40)], RALLY).type == mav.MAV_MISSION_NO_SPACE


def test_second_client_is_denied_the_fence_while_first_uploads_but_may_upload_rally():
    h = Harness()
    a, b = Client(h, A_PEER), Client(h, B_PEER)
    fence = fence_polygon(SQUARE)
    a.send(COUNT(1, 1, 4, FENCE))
    a.send(fence[0])
    refusal = b.send(COUNT(1, 1, 4, FENCE))
    (ack,) = of_type(refusal, ACK)
    assert ack.type == mav.MAV_MISSION_DENIED and ack.mission_type == FENCE
    assert [t.text for t in of_type(refusal, "STATUSTEXT")] == ["mission transfer in progress"]
    # Another type is another list: b's rally upload goes through meanwhile.
    (req,) = of_type(b.send(COUNT(1, 1, 1, RALLY)), REQ)
    assert of_type(b.send(rally_point(0, 5, 5)), ACK)[0].type == mav.MAV_MISSION_ACCEPTED
    out = []
    for m in fence[1:]:
        out = a.send(m)
    assert of_type(out, ACK)[0].type == mav.MAV_MISSION_ACCEPTED
    assert len(h.vehicle.plan_items(FENCE)) == 4 and len(h.vehicle.plan_items(RALLY)) == 1


def test_a_stalled_fence_upload_times_out_on_its_own_and_keeps_the_old_fence():
    h = Harness()
    old = fence_polygon(SQUARE)
    upload(h, old, FENCE)
    h.send(COUNT(1, 1, 4, FENCE), GCS)
    h.send(fence_polygon([(0, 0), (0, 9), (9, 9), (9, 0)])[0], GCS)
    out = h.advance(5.5, link=GCS)
    reqs = of_type(out, REQ)
    assert len(reqs) >= 15 and all(r.mission_type == FENCE and r.seq == 1 for r in reqs)
    (ack,) = of_type(out, ACK)
    assert ack.type == mav.MAV_MISSION_OPERATION_CANCELLED and ack.mission_type == FENCE
    assert any(t.text == "Fence upload timeout" for t in of_type(out, "STATUSTEXT"))
    assert all(same(a, b) for a, b in zip(download(h, FENCE), old))
