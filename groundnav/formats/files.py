"""Every file groundnav reads or writes goes through here: bounded reads, crash-safe writes.

Reading refuses what is not a regular file (``/dev/zero``, a FIFO) before reading a byte,
reads at most a stated number of bytes, and checks the structure a parser would recurse
or stall on (JSON/TOML nesting, dotted TOML keys, numbers of thousands of digits) so that
a crafted file is a `FileFormatError` naming the file, never a RecursionError, a
MemoryError or a hang.

Writing puts a temporary file beside the target, fsyncs and renames it over the target.
A failure at any point (disk full, permission, power loss before the rename) leaves the
user's existing file untouched and removes the temporary file. A symlink is followed:
the file it points at is replaced and the link stays a link.
"""

from __future__ import annotations

import errno
import os
import re
import secrets
import stat
from pathlib import Path
from typing import Literal

from groundnav.formats.errors import FileFormatError

#: Mission files (`.plan`, `.waypoints`): about 20,000 QGC plan items.
MAX_MISSION_BYTES = 8 * 1024 * 1024
#: Parameter files and the TOML configuration.
MAX_SETTINGS_BYTES = 1024 * 1024
#: Telemetry logs read back.
MAX_LOG_BYTES = 2 * 1024 * 1024 * 1024
#: Deepest nesting of arrays/objects (a `.plan` needs 5) or dotted key levels (TOML).
MAX_NESTING = 64
#: Longest number; a float needs 17 significant digits and an exponent.
MAX_NUMBER_DIGITS = 100

# Linear in the text: possessive quantifiers, and an unterminated string runs to the end of
# its line (or file) instead of the search restarting at every quote inside it.
_JSON_STRING = re.compile(r'"(?:[^"\\\n]++|\\.)*+"?')
_TOML_STRING_OR_COMMENT = re.compile(
    r'"""(?:[^"\\]++|\\.|"(?!""))*+(?:"""|\Z)'
    r"|'''(?:[^']++|'(?!''))*+(?:'''|\Z)"
    r'|"(?:[^"\\\n]++|\\.)*+"?'
    r"|'[^'\n]*+'?"
    r"|#[^\n]*+"
)
_BRACKET = re.compile(r"[\[\]{}]")
_DIGITS = re.compile(r"(?<![0-9_])[0-9][0-9_]{%d,}" % MAX_NUMBER_DIGITS)
_KEY_RUN = re.compile(r"[A-Za-z0-9_\-. \t]++")


def read_bytes(path: str | os.PathLike[str], max_bytes: int) -> bytes:
    """The contents of a regular file of at most `max_bytes` bytes.

    Raises:
        FileFormatError: Not a regular file, or larger than `max_bytes`.
        IsADirectoryError: A directory.
        OSError: The file cannot be opened or read.
    """
    name = str(path)
    # O_NONBLOCK: opening a FIFO must not wait for a writer; it is refused below.
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            raise IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR), name)
        if not stat.S_ISREG(info.st_mode):
            raise FileFormatError(name, f"not a regular file ({_kind_of(info.st_mode)})")
        if info.st_size > max_bytes:
            raise FileFormatError(name, f"{info.st_size} bytes, larger than the {_size(max_bytes)} limit")
        chunks = []
        left = max_bytes + 1  # the file may grow after fstat
        while left > 0:
            chunk = os.read(fd, min(left, 1 << 20))
            if not chunk:
                break
            chunks.append(chunk)
            left -= len(chunk)
        if left <= 0:
            raise FileFormatError(name, f"larger than the {_size(max_bytes)} limit")
        return b"".join(chunks)
    finally:
        os.close(fd)


def read_text(path: str | os.PathLike[str], max_bytes: int) -> str:
    """A UTF-8 text file, bounded as `read_bytes`; parsers then call `check_structure`.

    Raises:
        FileFormatError: Not a regular file, too large, or not UTF-8.
        OSError: The file cannot be opened or read.
    """
    data = read_bytes(path, max_bytes)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise FileFormatError(str(path), f"not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    return text


def check_structure(text: str, source: str, syntax: Literal["text", "json", "toml"]) -> None:
    """Refuse text a parser would recurse, stall or spend minutes on.

    Strings (and TOML comments) are blanked first, so only the document's own brackets,
    keys and numbers count. Linear in the text's length.

    Raises:
        FileFormatError: Nesting deeper than `MAX_NESTING` or a number longer than
            `MAX_NUMBER_DIGITS` digits, naming the line.
    """
    if syntax == "json":
        bare = _JSON_STRING.sub("_", text)
    elif syntax == "toml":
        bare = _TOML_STRING_OR_COMMENT.sub(lambda m: "_" + "\n" * m.group().count("\n"), text)
    else:
        bare = text
    long_number = _DIGITS.search(bare)
    if long_number:
        raise FileFormatError(
            source, f"a number of more than {MAX_NUMBER_DIGITS} digits", line=_line(bare, long_number.start())
        )
    if syntax == "text":
        return
    depth = 0
    for bracket in _BRACKET.finditer(bare):
        depth += 1 if bracket.group() in "[{" else -1
        if depth > MAX_NESTING:
            raise FileFormatError(
                source, f"nested deeper than {MAX_NESTING} levels", line=_line(bare, bracket.start())
            )
    if syntax == "toml":
        for run in _KEY_RUN.finditer(bare):
            if run.group().count(".") > MAX_NESTING:
                raise FileFormatError(
                    source, f"a dotted key of more than {MAX_NESTING} levels", line=_line(bare, run.start())
                )


def write_text_atomic(path: str | os.PathLike[str], text: str, encoding: str = "utf-8") -> None:
    """Replace a file's contents with `text`, all or nothing.

    The temporary file lives in the target's directory (so the rename cannot cross file
    systems) and takes the existing file's permission bits, or 0o666 minus the umask for
    a new file. A symlink is resolved first, so its target is replaced and the link
    kept. Line endings in `text` are written as given.

    Args:
        path: The file to create or replace.
        text: The complete new contents.
        encoding: Text encoding.

    Raises:
        OSError: The file could not be written; the old file is unchanged.
    """
    target = Path(os.path.realpath(path))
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


def _line(text: str, offset: int) -> int:
    return text.count("\n", 0, offset) + 1


def _kind_of(mode: int) -> str:
    if stat.S_ISCHR(mode):
        return "a character device"
    if stat.S_ISBLK(mode):
        return "a block device"
    if stat.S_ISFIFO(mode):
        return "a pipe"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a plain file"


def _size(n_bytes: int) -> str:
    for unit, scale in (("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if n_bytes >= scale and n_bytes % scale == 0:
            return f"{n_bytes // scale} {unit}"
    return f"{n_bytes}-byte"
