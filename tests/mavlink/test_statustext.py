from vehicle_sim.mavlink.statustext import StatusTextService


def test_short_text_is_one_unchunked_message():
    (msg,) = StatusTextService().build(4, "Mode HOLD")
    assert (msg.text, msg.id, msg.chunk_seq, msg.severity) == ("Mode HOLD", 0, 0, 4)


def test_long_text_is_split_into_chunks_sharing_an_id():
    text = "x" * 120
    msgs = StatusTextService().build(6, text)
    assert [len(m.text) for m in msgs] == [50, 50, 20]
    assert len({m.id for m in msgs}) == 1 and msgs[0].id > 0
    assert [m.chunk_seq for m in msgs] == [0, 1, 2]
    assert "".join(m.text for m in msgs) == text


def test_text_of_exactly_two_chunks_ends_with_an_empty_chunk():
    msgs = StatusTextService().build(6, "y" * 100)
    assert [len(m.text) for m in msgs] == [50, 50, 0]
