"""Tab completion for the `:` command line: verbs, sub-commands, mode and parameter names, paths.

`complete(line, ...)` is pure (the file system aside): it returns the line Tab should
leave (extended to the candidates' longest common prefix, with a trailing space when
one word is left, as shells do) and every candidate, so the command line can list
them and cycle through them on the next Tabs. The grammar mirrors `commands.parse_command`.
"""

from __future__ import annotations

import os
import shlex
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from groundnav.model.modes import PX4_MODES
from groundnav.ui.commands import SCREENS

VERBS = ("arm", "disarm", "mode", "takeoff", "rtl", "land", "hold", "loiter", "auto", "mission", "wp", "param",
         "screen", "help")
WP_SUBCOMMANDS = ("load", "save", "upload", "write", "download", "list", "clear", "set", "changealt")
PARAM_SUBCOMMANDS = ("fetch", "set", "show", "load", "save")
MISSION_FILE_SUFFIXES = (".plan", ".waypoints", ".txt")
PARAM_FILE_SUFFIXES = (".params", ".param", ".parm", ".txt")


@dataclass(frozen=True)
class Completion:
    """What Tab does to a command line.

    Attributes:
        line: The line after Tab (unchanged when nothing more is common to the candidates).
        candidates: What the current word could become, sorted, as listed to the user (a path
            by its last part, as shells do); empty when nothing fits.
        lines: The whole line for each candidate, in the same order (for cycling).
    """

    line: str
    candidates: tuple[str, ...] = ()
    lines: tuple[str, ...] = ()


def _split(line: str) -> tuple[list[str], str]:
    """The finished words and the word being typed ("" after a space); tolerates an open quote."""
    for closing in ("", '"', "'"):
        try:
            words = shlex.split(line + closing)
        except ValueError:
            continue
        if closing or not line or not line[-1].isspace():
            return words[:-1], words[-1] if words else ""
        return words, ""
    parts = line.split()  # a trailing backslash: no closing quote helps
    return parts[:-1], parts[-1] if parts else ""


def _path_candidates(partial: str, suffixes: tuple[str, ...], cwd: Path) -> list[str]:
    """Folders (with a trailing /) and files with one of `suffixes` whose path starts with `partial`."""
    head, sep, stem = partial.rpartition("/")
    folder = Path(os.path.expanduser(head + sep)) if sep else Path(".")
    if not folder.is_absolute():
        folder = cwd / folder
    try:
        entries = list(folder.iterdir())
    except OSError:
        return []
    out = []
    for entry in entries:
        if not entry.name.startswith(stem) or (entry.name.startswith(".") and not stem.startswith(".")):
            continue
        if entry.is_dir():
            out.append(f"{head}{sep}{entry.name}/")
        elif entry.suffix.lower() in suffixes:
            out.append(f"{head}{sep}{entry.name}")
    return out


def _word_candidates(words: list[str], partial: str, param_names: Iterable[str], cwd: Path) -> list[str]:
    """Every word that fits after `words`, starting with `partial` (case-insensitive)."""
    low = [w.lower() for w in words]
    n = len(low)
    options: Iterable[str] = ()
    if n == 0:
        options = VERBS
    elif low[0] == "mode" and n == 1:
        options = [m.name.lower() for m in PX4_MODES]
    elif low[0] == "arm" and n == 1:
        options = ("throttle",)
    elif low[0] == "mission" and n == 1:
        options = ("start",)
    elif low[0] == "screen" and n == 1:
        options = SCREENS
    elif low[0] == "wp" and n == 1:
        options = WP_SUBCOMMANDS
    elif low[0] == "param" and n == 1:
        options = PARAM_SUBCOMMANDS
    elif low[0] == "param" and n == 2 and low[1] in ("set", "show"):
        return sorted(name for name in param_names if name.upper().startswith(partial.upper()))
    elif low[0] in ("wp", "param") and n == 2 and low[1] in ("load", "save"):
        suffixes = MISSION_FILE_SUFFIXES if low[0] == "wp" else PARAM_FILE_SUFFIXES
        return sorted(_path_candidates(partial, suffixes, cwd))
    return sorted(o for o in options if o.lower().startswith(partial.lower()))


def _join(words: list[str], last: str, finished: bool) -> str:
    """The line ending in `last`, quoted as needed; a space after it when finished (not a folder)."""
    line = " ".join(shlex.quote(w) for w in [*words, last])
    return line + " " if finished and not last.endswith("/") else line


def _last_part(word: str) -> str:
    """``missions/loop.plan`` -> ``loop.plan``, ``missions/sub/`` -> ``sub/``; other words unchanged."""
    name = word.rstrip("/").rsplit("/", 1)[-1]
    return name + "/" if word.endswith("/") else name


def complete(line: str, param_names: Iterable[str] = (), cwd: Path | None = None) -> Completion:
    """Complete the last word of a command line.

    Args:
        line: The text typed after ``:``.
        param_names: Parameter names known from the vehicle (for ``param set|show``).
        cwd: Folder relative paths start from (the working directory when None).

    Returns:
        The completed line and the candidates.
    """
    words, partial = _split(line)
    found = _word_candidates(words, partial, param_names, cwd or Path.cwd())
    if not found:
        return Completion(line)
    lines = tuple(_join(words, c, True) for c in found)
    shown = tuple(_last_part(c) for c in found)
    if len(found) == 1:
        return Completion(lines[0], shown, lines)
    common = os.path.commonprefix(found)  # one category per word, so one letter case: compare as they are
    grown = _join(words, common, False) if len(common) > len(partial) else line
    return Completion(grown, shown, lines)


def candidates_text(candidates: tuple[str, ...], current: int = -1, width: int = 0) -> str:
    """The candidates as one line of at most `width` cells (0: no limit), the current one in brackets.

    When they do not all fit, the shown window starts early enough to include the
    current candidate; "..." marks candidates left out before it and "(+N)" after.
    """
    marked = [f"[{c}]" if i == current else c for i, c in enumerate(candidates)]
    reserve = 0 if not width else len("... ") + len(f"  (+{len(marked)})")

    def fits(lo: int, hi: int) -> bool:
        return not width or len("  ".join(marked[lo:hi])) + reserve <= width

    lo = 0
    while current >= 0 and lo < current and not fits(lo, current + 1):
        lo += 1
    hi = lo + 1
    while hi < len(marked) and fits(lo, hi + 1):
        hi += 1
    text = ("... " if lo else "") + "  ".join(marked[lo:hi])
    return text + (f"  (+{len(marked) - hi})" if hi < len(marked) else "")
