"""A null-modem cable in software: two pseudo-terminals whose masters are relayed both ways.

Each end is a device path (``/dev/pts/N``) that a program opens as it would a telemetry
radio (pyserial sets it raw), so the vehicle and the ground station can each open
their own end, as ``socat pty pty`` would give them.
"""

from __future__ import annotations

import os
import pty
import select
import threading
import tty
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def serial_pair() -> Iterator[tuple[str, str]]:
    """Two device paths joined back to back, while the context is open."""
    (ma, sa), (mb, sb) = pty.openpty(), pty.openpty()
    for fd in (ma, mb):
        os.set_blocking(fd, False)
    for fd in (sa, sb):
        tty.setraw(fd)  # no echo or line editing before the programs open their ends
    paths = os.ttyname(sa), os.ttyname(sb)
    stop = threading.Event()

    def relay() -> None:
        peer = {ma: mb, mb: ma}
        while not stop.is_set():
            readable, _, _ = select.select([ma, mb], [], [], 0.05)
            for fd in readable:
                try:
                    data = os.read(fd, 65536)
                    os.write(peer[fd], data)
                except OSError:  # nothing to read, or the far end is full: dropped, as a radio would
                    continue

    thread = threading.Thread(target=relay, daemon=True, name="serial-pair")
    thread.start()
    try:
        yield paths
    finally:
        stop.set()
        thread.join(timeout=2)
        for fd in (ma, sa, mb, sb):
            os.close(fd)
