"""SVG snapshot comparison without pytest-textual-snapshot.

`export_screenshot()` SVG is reduced to its text grid (one line per terminal row, colours
dropped), which is stable across runs with frozen data, and compared with a committed
file under ``snapshots/``. Set ``GROUNDNAV_UPDATE_SNAPSHOTS=1`` to (re)write them.
"""

from __future__ import annotations

import html
import os
import re
from pathlib import Path

SNAPSHOT_DIR = Path(__file__).parent / "snapshots"
_TEXT = re.compile(r'<text class="[^"]*" x="([\d.]+)" y="([\d.]+)"[^>]*>(.*?)</text>')
_CHAR_WIDTH_PX = 12.2  # Textual's SVG export: 20 px font, 0.61 em per cell


def svg_to_text(svg: str) -> str:
    """The characters of an exported screenshot, one line per row, trailing blanks removed."""
    rows: dict[float, list[tuple[float, str]]] = {}
    for m in _TEXT.finditer(svg):
        x, y = float(m.group(1)), float(m.group(2))
        rows.setdefault(y, []).append((x, html.unescape(m.group(3)).replace("\xa0", " ")))
    lines = []
    for y in sorted(rows):
        line = ""
        for x, text in sorted(rows[y]):
            line = line.ljust(round(x / _CHAR_WIDTH_PX)) + text
        lines.append(line.rstrip())
    return "\n".join(lines).strip("\n") + "\n"


async def settled_screenshot(pilot, attempts: int = 5) -> str:
    """A screenshot taken once two consecutive ones agree (a loaded machine can lag a layout pass)."""
    await pilot.pause()
    previous = svg_to_text(pilot.app.export_screenshot())
    for _ in range(attempts):
        await pilot.pause(0.1)
        svg = pilot.app.export_screenshot()
        if svg_to_text(svg) == previous:
            return svg
        previous = svg_to_text(svg)
    return svg


def assert_matches_snapshot(svg: str, name: str) -> None:
    """Compare a screenshot with ``snapshots/<name>.txt`` (written when updating)."""
    text = svg_to_text(svg)
    path = SNAPSHOT_DIR / f"{name}.txt"
    if os.environ.get("GROUNDNAV_UPDATE_SNAPSHOTS") == "1":
        SNAPSHOT_DIR.mkdir(exist_ok=True)
        path.write_text(text, encoding="utf-8")
    assert path.exists(), f"no snapshot {path}; run with GROUNDNAV_UPDATE_SNAPSHOTS=1 to create it"
    expected = path.read_text(encoding="utf-8")
    if text != expected:
        if len(text.splitlines()) != len(expected.splitlines()):
            raise AssertionError(f"screen differs from {path.name}: {len(text.splitlines())} rows, expected "
                                 f"{len(expected.splitlines())}:\n{text}")
        diff = [f"row {i}: expected {a!r}\n        got      {b!r}" for i, (a, b) in enumerate(zip(expected.splitlines(), text.splitlines())) if a != b]
        raise AssertionError(f"screen differs from {path.name} in {len(diff)} row(s):\n" + "\n".join(diff[:8]))
