"""Regenerate ``groundnav_v20.py`` from ``groundnav.xml`` with pymavlink's own mavgen.

Run ``python mavlink_dialect/generate.py`` after editing the XML (or after a
pymavlink upgrade changes mavgen's output); the dialect test compares the
committed module with a fresh generation.
"""

from __future__ import annotations

import contextlib
import io
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
XML = HERE / "groundnav.xml"
MODULE = HERE / "groundnav_v20.py"


def generated_source(xml: Path = XML) -> str:
    """The Python 3, MAVLink 2 module mavgen makes of ``xml``."""
    from pymavlink.generator import mavgen  # build-time only: never imported at run time

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / MODULE.name
        opts = mavgen.Opts(str(out), wire_protocol="2.0", language="Python3", validate=True)
        with contextlib.redirect_stdout(io.StringIO()) as chatter:
            ok = mavgen.mavgen(opts, [str(xml)])
        if not ok:
            raise RuntimeError(f"mavgen failed on {xml}:\n{chatter.getvalue()}")
        return out.read_text(encoding="utf-8")


def main() -> int:
    source = generated_source()
    tmp = MODULE.with_suffix(".py.tmp")
    tmp.write_text(source, encoding="utf-8")
    tmp.replace(MODULE)
    print(f"wrote {MODULE} ({len(source)} characters) from {XML.name}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
