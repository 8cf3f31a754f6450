"""Parameter files: the three layouts read, malformed lines named, QGC layout written."""

from pathlib import Path

import pytest

from groundnav.formats.params import ParamFileError, parse_params, read_params, write_params


def test_param_files_in_all_three_layouts_parse():
    text = "# comment\n1\t1\tA_ONE\t1.5\t9\nB_TWO,2\nC_THREE 3  # trailing\n"
    assert [(e.name, e.value) for e in parse_params(text)] == [("A_ONE", 1.5), ("B_TWO", 2.0), ("C_THREE", 3.0)]


def test_malformed_param_file_names_the_line():
    with pytest.raises(ParamFileError, match=":2: value 'x' of B is not a number"):
        parse_params("A 1\nB x\n", "f.params")
    with pytest.raises(ParamFileError, match="appears twice"):
        parse_params("A 1\nA 2\n")


def test_written_param_file_reads_back_the_same_values(tmp_path: Path):
    path = tmp_path / "out.params"
    write_params(path, [("MPC_XY_CRUISE", 2.5, False), ("SYS_AUTOSTART", 4001.0, True)])
    assert [(e.name, e.value) for e in read_params(path)] == [("MPC_XY_CRUISE", 2.5), ("SYS_AUTOSTART", 4001.0)]
    assert "1\t1\tSYS_AUTOSTART\t4001\t6" in path.read_text(encoding="utf-8")


def test_a_binary_file_is_refused_naming_the_file(tmp_path):
    path = tmp_path / "vehicle.params"
    path.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(ParamFileError, match="vehicle.params: not UTF-8"):
        read_params(path)


def test_a_parm_file_is_written_in_mavproxys_layout_and_reads_back(tmp_path: Path):
    path = tmp_path / "out.parm"
    write_params(path, [("NAV_ACC_RAD", 0.1, False), ("SYS_AUTOSTART", 4001.0, True)])
    assert path.read_text(encoding="utf-8") == "NAV_ACC_RAD      0.1\nSYS_AUTOSTART    4001\n"
    assert [(e.name, e.value) for e in read_params(path)] == [("NAV_ACC_RAD", 0.1), ("SYS_AUTOSTART", 4001.0)]
