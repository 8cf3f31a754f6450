"""200-item upload and download complete with 30 % of messages lost each way."""

from __future__ import annotations

from dataclasses import replace

import pytest

from groundnav.model.mission import MissionItem, waypoint
from groundnav.protocol.mission import MissionDownload, MissionUpload
from groundnav.protocol.mission_server import MissionServer
from tests.groundnav.mission_harness import LossyLink

# On the 1e-7 deg grid of MISSION_ITEM_INT, so the vehicle's copy compares equal.
ITEMS = tuple(
    waypoint(round(47.39 + i * 1e-5, 7), round(8.54 + (i % 7) * 1e-5, 7), 10.0 + i % 40)
    for i in range(200)
)


def _without_current(items: tuple[MissionItem, ...]) -> tuple[MissionItem, ...]:
    return tuple(replace(i, current=False) for i in items)


@pytest.mark.parametrize("seed", [1, 2])
def test_200_item_upload_completes_at_30_percent_loss_each_way(seed):
    server = MissionServer()
    link = LossyLink(loss=0.3, seed=seed)
    upload = MissionUpload(ITEMS)
    result = link.run(upload, server)
    assert result is not None and result.ok, result
    assert server.lists[0] == ITEMS
    for side in ("gcs", "vehicle"):
        assert 0.25 < link.dropped[side] / link.sent[side] < 0.35
    assert upload.resends > 0


@pytest.mark.parametrize("seed", [3, 4])
def test_200_item_download_completes_at_30_percent_loss_each_way(seed):
    server = MissionServer()
    server.lists[0] = ITEMS
    link = LossyLink(loss=0.3, seed=seed)
    download = MissionDownload()
    result = link.run(download, server)
    assert result is not None and result.ok, result
    assert download.items[0].current and not any(i.current for i in download.items[1:])
    assert _without_current(download.items) == _without_current(ITEMS)
    for side in ("gcs", "vehicle"):
        assert 0.25 < link.dropped[side] / link.sent[side] < 0.35
    assert download.resends > 0


def test_lossless_link_needs_no_resends():
    server = MissionServer()
    link = LossyLink(loss=0.0)
    upload = MissionUpload(ITEMS)
    assert link.run(upload, server).ok
    assert upload.resends == 0 and link.sent["gcs"] == 201  # COUNT + one per item
