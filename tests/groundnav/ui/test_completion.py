"""Tab completion of the `:` command line (pure: the grammar and the file system)."""

from pathlib import Path

import pytest

from groundnav.ui.commands import parse_command
from groundnav.ui.completion import candidates_text, complete

PARAMS = ("MPC_XY_CRUISE", "MPC_Z_VEL_MAX_UP", "NAV_ACC_RAD")


@pytest.mark.parametrize(
    ("line", "completed"),
    [
        ("w", "wp "),
        ("wp u", "wp upload "),
        ("wp DOWN", "wp download "),  # case-insensitive, as the parser
        ("mission s", "mission start "),
        ("screen h", "screen health "),
        ("mode po", "mode posctl"),  # posctl and posctl_slow agree this far
        ("mode rt", "mode rtl "),
        ("param fe", "param fetch "),
        ("param set nav", "param set NAV_ACC_RAD "),
        ("param show mpc", "param show MPC_"),
    ],
)
def test_tab_completes_as_far_as_the_candidates_agree(line, completed):
    assert complete(line, PARAMS).line == completed


def test_every_completed_command_line_parses():
    for line in ("wp u", "mission s", "screen h", "mode rt", "param fe", "di"):
        parse_command(complete(line, PARAMS).line)


def test_ambiguous_word_lists_every_candidate_with_its_whole_line():
    c = complete("wp ", PARAMS)
    assert c.line == "wp "
    assert {"upload", "download", "load", "save", "clear", "set", "changealt"} <= set(c.candidates)
    assert c.lines[c.candidates.index("upload")] == "wp upload "
    assert complete("mode m", PARAMS).candidates == ("manual", "mission")


def test_nothing_fits_leaves_the_line_alone():
    for line in ("fly ", "wp upload ", "param set ZZZ"):
        c = complete(line, PARAMS)
        assert (c.line, c.candidates) == (line, ())


def test_parameter_names_come_only_from_the_downloaded_list():
    assert complete("param set mpc_", ()).candidates == ()
    assert complete("param set mpc_", PARAMS).candidates == ("MPC_XY_CRUISE", "MPC_Z_VEL_MAX_UP")


def test_file_arguments_complete_folders_and_matching_files(tmp_path: Path):
    (tmp_path / "my missions").mkdir()
    (tmp_path / "my missions" / "loop.plan").write_text("{}")
    (tmp_path / "my missions" / "loop.waypoints").write_text("")
    (tmp_path / "my missions" / "loop.params").write_text("")
    (tmp_path / "notes.md").write_text("")
    assert complete("wp load my", cwd=tmp_path).line == "wp load 'my missions/'"
    c = complete("wp load 'my missions/l", cwd=tmp_path)
    assert c.candidates == ("loop.plan", "loop.waypoints")  # listed by name, as shells do
    assert c.line == "wp load 'my missions/loop.'"
    assert parse_command(c.lines[0]).path == "my missions/loop.plan"
    assert complete("param load 'my missions/l", cwd=tmp_path).lines == ("param load 'my missions/loop.params' ",)
    assert complete("wp save n", cwd=tmp_path).candidates == ()  # not a mission file
    absolute = complete(f"wp load {tmp_path}/my\\ missions/loop.p", cwd=Path("/"))
    assert absolute.lines == (f"wp load '{tmp_path}/my missions/loop.plan' ",)


def test_candidate_list_marks_the_current_one_and_keeps_it_in_view():
    words = tuple(f"w{i:02d}" for i in range(30))
    assert candidates_text(words) == "  ".join(words)
    text = candidates_text(words, 1, width=40)
    shown = text.split("  (+")[0].split("  ")
    assert shown[:2] == ["w00", "[w01]"] and text.endswith(f"  (+{30 - len(shown)})")
    assert len(text) <= 40
    late = candidates_text(words, 27, width=40)
    assert late.startswith("... ") and "[w27]" in late and "w00" not in late and len(late) <= 40
