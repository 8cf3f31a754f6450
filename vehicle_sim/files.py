"""Every file vehicle-sim reads or writes goes through here: bounded reads, crash-safe writes.

The flight computer's twin of groundnav's ``formats/files.py`` (the two programs share
no code at run time). Reading refuses what is not a regular file (``/dev/zero``, a FIFO)
before reading a byte, reads at most a stated number of bytes, and checks the structure
a parser would recurse or stall on (JSON/TOML nesting, dotted TOML keys, numbers of
thousands of digits), so a crafted file is an `UnreadableFile` naming the file, never a
RecursionError, a MemoryError or a hang.

Writing puts a temporary file beside the target, fsyncs and renames it over the target,
so a failure leaves the old file whole; a symlink is followed (its target is replaced,
the link kept).
"""

from __future__ import annotations

import errno
import os
import tomllib
import re
import secrets
import stat
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Literal, TextIO



class UnreadableFile(ValueError):
    """A file refused before parsing: not a regular file, too large, not UTF-8, too deeply nested."""

    def __init__(self, source: str, reason: str, line: int | None = None) -> None:
        self.source = source
        self.reason = reason
        self.line = line
        super().__init__(f"{source}:{line}: {reason}" if line is not None else f"{source}: {reason}")

#: Mission files (`.plan`, `.waypoints`): about 20,000 QGC plan items.
MAX_MISSION_BYTES = 8 * 1024 * 1024
#: Parameter files, scenario and world TOML.
MAX_SETTINGS_BYTES = 1024 * 1024
#: Flight logs replayed (ULog, DataFlash).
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


def read_bytes(path: str | os.PathLike[str], max_bytes: int, head_bytes: int | None = None) -> bytes:
    """The contents of a regular file of at most `max_bytes` bytes (only its first
    `head_bytes` if given, to tell a format by its magic).

    Raises:
        UnreadableFile: Not a regular file, or larger than `max_bytes`.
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
            raise UnreadableFile(name, f"not a regular file ({_kind_of(info.st_mode)})")
        if info.st_size > max_bytes:
            raise UnreadableFile(name, f"{info.st_size} bytes, larger than the {_size(max_bytes)} limit")
        if head_bytes is not None:
            return os.read(fd, head_bytes)
        chunks = []
        left = max_bytes + 1  # the file may grow after fstat
        while left > 0:
            chunk = os.read(fd, min(left, 1 << 20))
            if not chunk:
                break
            chunks.append(chunk)
            left -= len(chunk)
        if left <= 0:
            raise UnreadableFile(name, f"larger than the {_size(max_bytes)} limit")
        return b"".join(chunks)
    finally:
        os.close(fd)


def read_text(path: str | os.PathLike[str], max_bytes: int) -> str:
    """A UTF-8 text file, bounded as `read_bytes`; parsers then call `check_structure`.

    Raises:
        UnreadableFile: Not a regular file, too large, or not UTF-8.
        OSError: The file cannot be opened or read.
    """
    data = read_bytes(path, max_bytes)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise UnreadableFile(str(path), f"not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    return text


def read_settings_toml(path: str | os.PathLike[str]) -> dict:
    """A settings TOML file (scenario, world, campaign), bounded and structure-checked, parsed.

    Raises:
        UnreadableFile: refused before parsing, or not TOML (the message names the file).
        OSError: The file cannot be opened or read.
    """
    text = read_text(path, MAX_SETTINGS_BYTES)
    check_structure(text, str(path), "toml")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise UnreadableFile(str(path), f"not TOML: {exc}") from None


def check_structure(text: str, source: str, syntax: Literal["text", "json", "toml"]) -> None:
    """Refuse text a parser would recurse, stall or spend minutes on.

    Strings (and TOML comments) are blanked first, so only the document's own brackets,
    keys and numbers count. Linear in the text's length.

    Raises:
        UnreadableFile: Nesting deeper than `MAX_NESTING` or a number longer than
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
        raise UnreadableFile(
            source, f"a number of more than {MAX_NUMBER_DIGITS} digits", line=_line(bare, long_number.start())
        )
    if syntax == "text":
        return
    depth = 0
    for bracket in _BRACKET.finditer(bare):
        depth += 1 if bracket.group() in "[{" else -1
        if depth > MAX_NESTING:
            raise UnreadableFile(
                source, f"nested deeper than {MAX_NESTING} levels", line=_line(bare, bracket.start())
            )
    if syntax == "toml":
        for run in _KEY_RUN.finditer(bare):
            if run.group().count(".") > MAX_NESTING:
                raise UnreadableFile(
                    source, f"a dotted key of more than {MAX_NESTING} levels", line=_line(bare, run.start())
                )


@contextmanager
def atomic_writer(path: str | os.PathLike[str], newline: str | None = None) -> Iterator[TextIO]:
    """A UTF-8 text file that replaces `path` when the block ends without an exception.

    The temporary file lives in the target's directory (so the rename cannot cross file
    systems) and takes the existing file's permission bits, or 0o666 minus the umask for
    a new file. A symlink is resolved first, so its target is replaced and the link kept.

    Args:
        path: The file to create or replace.
        newline: As `open`'s (``""`` for the csv module).

    Raises:
        OSError: The file could not be written; the old file is unchanged.
    """
    target = Path(os.path.realpath(path))
    tmp = target.with_name(f".{target.name}.{secrets.token_hex(4)}.tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline=newline) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        if target.exists():
            os.chmod(tmp, target.stat().st_mode & 0o7777)
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _fsync_directory(target.parent)


def write_text_atomic(path: str | os.PathLike[str], text: str) -> None:
    """Replace a file's contents with `text`, all or nothing (see `atomic_writer`)."""
    with atomic_writer(path) as f:
        f.write(text)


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
