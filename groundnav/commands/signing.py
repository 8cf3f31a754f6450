"""`groundnav signing setup --key FILE`: install a MAVLink 2 signing key on the vehicle.

Sends SETUP_SIGNING over the link in use (signed with ``--signing-key`` when the
vehicle already signs), then switches to the new key and succeeds once a
heartbeat signed with it arrives. The vehicle takes an unsigned request only
while it has no key and only on a link it trusts (serial or localhost); it
keeps the key across restarts only when run with ``--state-dir``.
"""

from __future__ import annotations

import argparse
import threading
import time
from pathlib import Path
from typing import Any

from groundnav.commands.common import EXIT_OK, CommandFailed, add_link_options, connect, progress

#: Seconds to wait, per attempt, for the vehicle's answer and then for a heartbeat under the new key.
_ANSWER_WAIT_S = 0.5
_SIGNED_WAIT_S = 2.5
_ATTEMPTS = 3


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``signing setup``."""
    parser = subparsers.add_parser("signing", help="MAVLink 2 signing: install a key on the vehicle",
                                   description="MAVLink 2 message signing.")
    actions = parser.add_subparsers(dest="signing_action", metavar="ACTION", required=True)
    setup = actions.add_parser(
        "setup",
        help="send the vehicle a signing key (SETUP_SIGNING) over the link in use",
        description=__doc__.splitlines()[0].split(": ", 1)[1],
    )
    setup.add_argument("--key", type=Path, required=True, metavar="FILE",
                       help="the new key: FILE's first line is the passphrase (chmod 600), as for --signing-key")
    add_link_options(setup)
    setup.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Handler of ``groundnav signing setup``."""
    from groundnav.link import messages as mav
    from groundnav.link.signing import SigningKeyError, load_key

    try:
        new_key = load_key(args.key)
    except SigningKeyError as exc:
        raise CommandFailed(str(exc)) from None
    with connect(args, log_name="signing") as (station, sysid):
        link = station.link
        old_key = link.signing.key
        texts: list[str] = []
        signed = threading.Event()

        def watch(msg: Any, _now: float) -> None:
            if msg.get_srcSystem() != sysid:
                return
            if msg.get_type() == "STATUSTEXT" and "igning" in msg.text:
                texts.append(msg.text)
            elif msg.get_type() == "HEARTBEAT" and msg.get_signed() and link.signing.key == new_key:
                signed.set()

        unsubscribe = link.subscribe(watch)
        try:
            for attempt in range(1, _ATTEMPTS + 1):
                link.send(mav.make("SETUP_SIGNING", target_system=sysid, target_component=1,
                                   secret_key=list(new_key), initial_timestamp=link.signing.now_ticks()))
                time.sleep(_ANSWER_WAIT_S)  # the answer comes under the old key
                refused = [t for t in texts if "refused" in t]
                if refused:
                    raise CommandFailed(f"vehicle {sysid} refused the key: {refused[-1]}")
                link.set_key(new_key)
                if signed.wait(_SIGNED_WAIT_S):
                    progress(f"vehicle {sysid} now signs with the key from {args.key}")
                    return EXIT_OK
                link.set_key(old_key)
                progress(f"no heartbeat signed with the new key yet (attempt {attempt}/{_ATTEMPTS})")
        finally:
            unsubscribe()
    raise CommandFailed(f"vehicle {sysid} did not start signing with the new key")
