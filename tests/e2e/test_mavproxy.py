"""MAVProxy, the real program, against `vehicle-sim run` (issue 21: "MAVProxy with the same
passphrase (`signing setup`) works").

MAVProxy is not a dependency: 1.8.75 requires opencv-python, vtk, matplotlib and
quantized-mesh-tile on Linux (README, dependencies), so this test skips when
`mavproxy.py` is absent; ``pip install --no-deps mavproxy pynmeagps defusedxml`` is enough
to run it. Its shell is driven through stdin (it reads commands line by line from a pipe
until end of file), each answer awaited on its stdout.

The vehicle starts with no key; MAVProxy's `signing setup PASSPHRASE` installs one over
the localhost link, groundnav with a key file holding the same passphrase then uploads a
plan and sees a signing vehicle, and MAVProxy, signing, reads a parameter and lists the
mission, fence, rally points and the FTP root the vehicle holds.
"""

from __future__ import annotations

import os
import queue
import re
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from groundnav.formats.mission_file import load_mission
from groundnav.model.geofence import transfer_lists
from tests.e2e.test_vehicle_run import ROOT, _free_udp_port, _start, _stop, _wait_for_line
from vehicle_sim.mavlink.metadata import PARAMETERS_PATH

pytestmark = [pytest.mark.e2e, pytest.mark.xdist_group("e2e")]

#: One word: MAVProxy splits its command line on spaces and takes the first word as the passphrase.
PASSPHRASE = "correct-horse-battery-staple"
PLAN = ROOT / "missions" / "loop-fenced.plan"
#: One item as MAVProxy prints it in `wp list` / `fence list` / `rally list`: command frame lat lon alt.
ITEM_LINE = re.compile(r"^(\d+) (\d+) (-?\d+\.\d+) (-?\d+\.\d+) (-?\d+\.\d+) p1=")


def _mavproxy() -> str | None:
    beside_python = Path(sys.executable).with_name("mavproxy.py")
    return str(beside_python) if beside_python.exists() else shutil.which("mavproxy.py")


class Shell:
    """MAVProxy's command line on a pipe: :meth:`send` a command, :meth:`expect` its output."""

    def __init__(self, program: str, master: str, cwd: Path) -> None:
        modules = "link,signing,wp,fence,rally,param,ftp"  # no console, map or GUI module
        self.proc = subprocess.Popen(
            [sys.executable, program, f"--master={master}", "--no-state", f"--default-modules={modules}"],
            cwd=cwd, env=dict(os.environ, PYTHONUNBUFFERED="1"), text=True,
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        )  # fmt: skip
        self.lines: queue.Queue[str] = queue.Queue()
        self.seen: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.put(line.rstrip("\n"))

    def send(self, command: str) -> None:
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()

    def expect(self, pattern: str, timeout_s: float = 10.0) -> list[str]:
        """The lines up to and including the first that matches ``pattern`` (a regex)."""
        got: list[str] = []
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                line = self.lines.get(timeout=0.1)
            except queue.Empty:
                continue
            self.seen.append(line)
            got.append(line)
            if re.search(pattern, line):
                return got
        raise AssertionError(f"MAVProxy printed no {pattern!r} within {timeout_s} s; its output:\n" + "\n".join(self.seen[-60:]))

    def items(self, command: str, count: int) -> list[tuple[int, int, float, float, float]]:
        """Send a `... list` command and parse the ``count`` items it prints."""
        self.send(command)
        self.expect(rf"Requesting {count} ")
        rows = []
        while len(rows) < count:
            line = self.expect(ITEM_LINE.pattern)[-1]
            cmd, frame, lat, lon, alt = ITEM_LINE.match(line).groups()
            rows.append((int(cmd), int(frame), float(lat), float(lon), float(alt)))
        return rows

    def close(self) -> None:
        try:
            self.proc.stdin.close()  # end of input: MAVProxy's shell stops
            self.proc.wait(timeout=10)
        except (OSError, subprocess.TimeoutExpired):
            self.proc.kill()
            self.proc.wait()


def _expected(items) -> list[tuple[int, int, float, float, float]]:
    return [(i.command, i.frame, i.lat_deg, i.lon_deg, i.alt_m) for i in items]


def _assert_same(listed, expected) -> None:
    assert [row[:2] for row in listed] == [row[:2] for row in expected]
    for got, want in zip(listed, expected):
        assert got[2:] == pytest.approx(want[2:], abs=1e-6)


@pytest.mark.timeout(120)
def test_mavproxy_signing_setup_then_signed_param_mission_fence_rally_and_ftp(tmp_path):
    program = _mavproxy()
    if program is None:
        pytest.skip("mavproxy.py not installed (not a dependency: MAVProxy 1.8.75 requires opencv-python and vtk; "
                    "pip install --no-deps mavproxy pynmeagps defusedxml to run this test)")  # fmt: skip
    key_file = tmp_path / "signing.key"
    key_file.write_text(PASSPHRASE + "\n")
    key_file.chmod(0o600)
    gcs_port, api_port = _free_udp_port(), _free_udp_port()
    vehicle = _start(f"udpout:127.0.0.1:{api_port}", f"udpout:127.0.0.1:{gcs_port}")
    shell = Shell(program, f"udpin:127.0.0.1:{gcs_port}", tmp_path)  # starts while the vehicle boots
    try:
        _wait_for_line(vehicle, "vehicle-sim: ready", 120.0)
        shell.expect(r"Received \d+ parameters", 30.0)  # connected, unsigned: the vehicle has no key yet
        shell.send(f"signing setup {PASSPHRASE}")
        shell.expect("Signing key installed")  # the vehicle's STATUSTEXT, said under the old (no) key

        upload = subprocess.run(
            [sys.executable, "-m", "groundnav", "mission", "upload", str(PLAN), "--connect",
             f"udpin:127.0.0.1:{api_port}", "--signing-key", str(key_file), "--no-log"],
            cwd=ROOT, capture_output=True, text=True, timeout=60,
        )  # fmt: skip
        assert upload.returncode == 0, upload.stdout + upload.stderr
        assert "connected to vehicle 1 (signed)" in upload.stderr + upload.stdout  # the vehicle now signs

        shell.send("param fetch MIS_TAKEOFF_ALT")  # answered only if MAVProxy signs with the same key
        assert re.fullmatch(r"MIS_TAKEOFF_ALT = \d+\.\d+", shell.expect(r"MIS_TAKEOFF_ALT = ")[-1].split("> ")[-1])
        lists = {name: items for name, _, items in transfer_lists(load_mission(PLAN))}
        for name, command in (("mission", "wp list"), ("fence", "fence list"), ("rally", "rally list")):
            _assert_same(shell.items(command, len(lists[name])), _expected(lists[name]))
        shell.send("ftp list /")
        top = PARAMETERS_PATH.strip("/").split("/")[0]
        shell.expect(rf"^\s*D {top}$")
        assert not any("Signing: dropped" in line for line in shell.seen)  # nothing MAVProxy sent was refused
    finally:
        shell.close()
        _stop(vehicle)
