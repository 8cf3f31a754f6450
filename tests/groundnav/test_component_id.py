import os

from groundnav.component_id import SPARE_COMPONENT_IDS, claim_component


def test_a_second_process_gets_a_spare_id_and_a_released_id_is_free_again(tmp_path):
    first = claim_component(190, tmp_path / "locks")
    second = claim_component(190, tmp_path / "locks")
    assert (first.component_id, first.claimed) == (190, True)
    assert second.claimed and second.component_id == SPARE_COMPONENT_IDS[0] == 25
    first.release()
    again = claim_component(190, tmp_path / "locks")
    assert again.component_id == 190
    for claim in (second, again):
        claim.release()


def test_spare_ids_skip_the_telemetry_radio_and_stay_in_the_user_range():
    assert 68 not in SPARE_COMPONENT_IDS
    assert min(SPARE_COMPONENT_IDS) == 25 and max(SPARE_COMPONENT_IDS) == 99


def test_a_lock_dir_others_can_write_is_not_trusted(tmp_path):
    shared = tmp_path / "shared"
    shared.mkdir()
    os.chmod(shared, 0o777)
    claim = claim_component(190, shared)
    assert (claim.component_id, claim.claimed) == (190, False)
    assert list(shared.iterdir()) == []
