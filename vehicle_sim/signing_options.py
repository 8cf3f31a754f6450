"""``--signing-key FILE`` and ``--state-dir DIR`` for every vehicle-sim program that opens a link.

The key comes from ``--signing-key`` (a passphrase file, see
:func:`vehicle_sim.mavlink.signing.read_key_file`), else from the key a
ground station installed earlier and ``--state-dir`` kept; a key set over
the link (SETUP_SIGNING) survives a restart only with ``--state-dir``, so an
unsigned run never inherits one.
"""

from __future__ import annotations

import argparse
import functools
import time
from pathlib import Path

from vehicle_sim.mavlink.signing import (
    KeyFileError,
    SigningPolicy,
    load_state_key,
    read_key_file,
    save_state_key,
)


def add_signing_options(parser: argparse.ArgumentParser) -> None:
    """Add ``--signing-key`` and ``--state-dir`` to a subcommand's parser."""
    parser.add_argument(
        "--signing-key", type=Path, default=None, metavar="FILE",
        help="sign the link (MAVLink 2): FILE's first line is the passphrase, the key its SHA-256 "
             "(MAVProxy's 'signing setup'); FILE must not be readable by others (chmod 600)",
    )  # fmt: skip
    parser.add_argument(
        "--state-dir", type=Path, default=None, metavar="DIR",
        help="keep the signing key a ground station sets across restarts in DIR/signing.key (mode 0600); "
             "without it nothing is kept",
    )  # fmt: skip


def policy_from_args(args: argparse.Namespace) -> SigningPolicy:
    """The signing policy the options ask for.

    Raises:
        KeyFileError: the key file or the kept key cannot be used, or DIR cannot be created.
    """
    state_dir: Path | None = args.state_dir
    store = None
    if state_dir is not None:
        try:
            state_dir.mkdir(mode=0o700, parents=True, exist_ok=True)
        except OSError as exc:
            raise KeyFileError(f"state directory {state_dir}: {exc.strerror}") from None
        store = functools.partial(save_state_key, state_dir)
    if args.signing_key is not None:
        key = read_key_file(args.signing_key)
        if store is not None:
            store(key)
    else:
        key = load_state_key(state_dir) if state_dir is not None else None
    return SigningPolicy(key, time.time, store)
