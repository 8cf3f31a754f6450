"""Crash-safe file replacement: write a temporary file beside the target, fsync, rename.

A failure at any point (disk full, permission, power loss before the rename) leaves the
user's existing file untouched and removes the temporary file.
"""

from __future__ import annotations

import os
import secrets
from pathlib import Path


def write_text_atomic(path: str | os.PathLike[str], text: str, encoding: str = "utf-8") -> None:
    """Replace a file's contents with `text`, all or nothing.

    The temporary file lives in the target's directory (so the rename cannot cross file
    systems) and takes the existing file's permission bits, or 0o666 minus the umask for
    a new file. Line endings in `text` are written as given.

    Args:
        path: The file to create or replace.
        text: The complete new contents.
        encoding: Text encoding.

    Raises:
        OSError: The file could not be written; the old file is unchanged.
    """
    target = Path(path)
    data = text.encode(encoding)
    tmp = target.with_name(f".{target.name}.{secrets.token_hex(4)}.tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    try:
        try:
            view = memoryview(data)
            while view:
                written = os.write(fd, view)
                view = view[written:]
            os.fsync(fd)
        finally:
            os.close(fd)
        if target.exists():
            os.chmod(tmp, target.stat().st_mode & 0o7777)
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _fsync_directory(target.parent)


def _fsync_directory(directory: Path) -> None:
    # Makes the rename itself durable; some file systems refuse to open a directory.
    try:
        dir_fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(dir_fd)
    except OSError:
        pass
    finally:
        os.close(dir_fd)
