"""A ground-station session: link + tlog + telemetry store, and a driver for sans-IO protocols.

The CLI commands and the TUI both start here::

    with Station.open(config, log_name="status") as station:
        sysid = station.wait_vehicle(10.0)
        snap = station.snapshot(sysid)
        result = station.run(CommandSender(arm(), sysid), timeout_s=10.0)

`Station.run` pumps any protocol machine with the sans-IO shape (``start(now_s)``,
``on_message(msg, now_s)``, ``on_tick(now_s)`` each returning messages to send,
``done``, ``result``) over the link, on the caller's thread.
"""

from __future__ import annotations

import queue
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol

from groundnav.component_id import ComponentClaim, claim_component
from groundnav.config import Config, with_overrides
from groundnav.link.mavlink_io import MavlinkLink, open_link
from groundnav.link.tlog import TlogWriter, tlog_path
from groundnav.model.health import VehicleHealth, grade_vehicle
from groundnav.model.telemetry import TelemetryStore, VehicleSnapshot

_PUMP_WAIT_S = 0.01


class ProtocolMachine(Protocol):
    """The sans-IO protocol shape `Station.run` drives."""

    @property
    def done(self) -> bool: ...

    @property
    def result(self) -> Any: ...

    def start(self, now_s: float) -> list[Any]: ...

    def on_message(self, msg: Any, now_s: float) -> list[Any]: ...

    def on_tick(self, now_s: float) -> list[Any]: ...


class Station:
    """One connection with its telemetry; close it (or use ``with``) to stop and flush the tlog."""

    def __init__(self, config: Config, link: MavlinkLink, claim: ComponentClaim | None = None) -> None:
        """Wrap a running link; `Station.open` is the usual constructor."""
        self.config = config
        self.link = link
        self._claim = claim
        self.telemetry = TelemetryStore(config.telemetry)
        self._unsubscribe = link.subscribe(self.telemetry.ingest)

    @classmethod
    def open(
        cls,
        config: Config,
        log_name: str,
        clock: Callable[[], float] = time.monotonic,
    ) -> Station:
        """Open the configured link, recording to ``<log_dir>/<stamp>-<log_name>.tlog`` if enabled.

        The link's component id is this process's own (`claim_component`):
        ``config.link.source_component`` unless another groundnav here uses it;
        ``station.config`` has the one in use.

        Raises:
            LinkError: the link cannot be opened.
            OSError: the tlog cannot be created.
        """
        claim = claim_component(config.link.source_component)
        config = with_overrides(config, link={"source_component": claim.component_id})
        tlog = None
        try:
            if config.log.enabled:
                tlog = TlogWriter(tlog_path(Path(config.log.log_dir), log_name))
            link = open_link(config.link, tlog=tlog, clock=clock)
        except Exception:
            if tlog is not None:
                tlog.close()
            claim.release()
            raise
        return cls(config, link, claim)

    @property
    def tlog_path(self) -> Path | None:
        """Where this session is recorded, None if not recording."""
        return None if self.link.tlog is None else self.link.tlog.path

    def close(self) -> None:
        """Stop the link, flush the tlog and free the component id."""
        self._unsubscribe()
        self.link.close()
        if self._claim is not None:
            self._claim.release()

    def __enter__(self) -> Station:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def wait_vehicle(self, timeout_s: float, sysid: int | None = None) -> int | None:
        """Block until a vehicle heartbeat (from `sysid` if given); its sysid or None on timeout."""
        return self.link.wait_vehicle(timeout_s, sysid)

    def snapshot(self, sysid: int) -> VehicleSnapshot | None:
        """The vehicle's telemetry now."""
        return self.telemetry.snapshot(sysid, self.link.now_s())

    def health(self, sysid: int) -> VehicleHealth | None:
        """The vehicle's graded health now."""
        snap = self.snapshot(sysid)
        return None if snap is None else grade_vehicle(snap, self.config.health)

    def wait_for(self, sysid: int, predicate: Callable[[VehicleSnapshot], bool], timeout_s: float) -> VehicleSnapshot | None:
        """Poll the telemetry until `predicate(snapshot)` holds; that snapshot, or None on timeout."""
        deadline = time.monotonic() + timeout_s
        while True:
            snap = self.snapshot(sysid)
            if snap is not None and predicate(snap):
                return snap
            if time.monotonic() >= deadline:
                return None
            time.sleep(0.02)

    def run(self, machine: ProtocolMachine, timeout_s: float) -> Any:
        """Drive `machine` over the link until it is done.

        Args:
            machine: a sans-IO protocol object (command sender, mission transfer, ...).
            timeout_s: safety limit on top of the machine's own timeouts, s.

        Returns:
            ``machine.result``.

        Raises:
            TimeoutError: the machine was not done after `timeout_s`.
            KeyboardInterrupt: passed on after sending the machine's ``cancel`` messages, if any.
        """
        inbox: queue.SimpleQueue[Any] = queue.SimpleQueue()
        unsubscribe = self.link.subscribe(lambda msg, _now: inbox.put(msg))
        clock = self.link.now_s
        try:
            deadline = clock() + timeout_s
            self.link.send_all(machine.start(clock()))
            while not machine.done:
                try:
                    msg = inbox.get(timeout=_PUMP_WAIT_S)
                except queue.Empty:
                    msg = None
                while msg is not None and not machine.done:
                    self.link.send_all(machine.on_message(msg, clock()))
                    try:
                        msg = inbox.get_nowait()
                    except queue.Empty:
                        msg = None
                if machine.done:
                    break
                now = clock()
                self.link.send_all(machine.on_tick(now))
                if now > deadline:
                    raise TimeoutError(f"protocol did not finish within {timeout_s:.0f} s")
            return machine.result
        except KeyboardInterrupt:
            # Tell the vehicle, so it does not wait out its own timeout (mission transfers).
            cancel = getattr(machine, "cancel", None)
            if cancel is not None:
                self.link.send_all(cancel(clock()))
            raise
        finally:
            unsubscribe()
