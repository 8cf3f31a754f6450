"""The `:` command line: MAVProxy's vocabulary parsed into typed commands.

`parse_command("mode auto")` returns a `Command`; unknown verbs or bad arguments raise
`CommandError` with a message naming what was wrong. Whether a command can move
motors is decided here, once, so every path to the vehicle (keys and the command
line) asks for confirmation the same way.
"""

from __future__ import annotations

import math
import shlex
from dataclasses import dataclass

from groundnav.model.modes import mode_from_name

#: Actions that can start, stop or redirect the motors: always confirmed.
MOTOR_ACTIONS = frozenset({"arm", "disarm", "set_mode", "takeoff", "mission_start", "wp_set"})

SCREENS = ("fly", "plan", "health", "params")

#: (usage, description) for the help screen, in the order shown.
VOCABULARY: tuple[tuple[str, str], ...] = (
    ("arm", "arm the motors (confirm)"),
    ("disarm", "disarm the motors (confirm)"),
    ("mode NAME", "PX4 mode: auto|mission, hold|loiter, rtl, land, takeoff, posctl, altctl, manual... (confirm)"),
    ("auto | hold | loiter | rtl | land", "bare mode names, as in MAVProxy (confirm)"),
    ("takeoff [ALT_M]", "take off, optionally to ALT_M metres above home (confirm)"),
    ("mission start", "start the uploaded mission from its first item (confirm)"),
    ("wp load FILE", "open a .plan or .waypoints file in the planner (no upload)"),
    ("wp save FILE", "save the planner's mission to a .plan or .waypoints file"),
    ("wp upload | wp write", "send the planner's mission to the vehicle"),
    ("wp download | wp list", "read the vehicle's mission into the planner"),
    ("wp clear", "clear the vehicle's mission"),
    ("wp set N", "make item N the vehicle's current item (confirm)"),
    ("wp changealt FIRST LAST ALT_M", "set the altitude of planner items FIRST..LAST"),
    ("fence circle RADIUS_M [out]", "planner: a fence circle at the selected item (out: keep-out zone)"),
    ("fence square SIDE_M [out]", "planner: a square fence polygon centred on the selected item"),
    ("fence clear | rally clear", "planner: drop the plan's fence or rally points"),
    ("rally add [ALT_M]", "planner: a rally point at the selected item (RTL lands there if nearer than home)"),
    ("fence move REF LAT LON", "planner: put vertex P1.2 (polygon 1, vertex 2) or circle C1's centre there"),
    ("fence insert P1.2", "planner: a new vertex after P1.2, halfway to the next"),
    ("fence delete REF", "planner: delete vertex P1.2, polygon P1 or circle C1"),
    ("fence in|out|toggle REF", "planner: make polygon P1 (or circle C1) keep-in or keep-out"),
    ("fence radius C1 RADIUS_M", "planner: set a fence circle's radius"),
    ("rally move|alt|delete R1 ...", "planner: rally point R1 to LAT LON, to ALT_M above home, or deleted"),
    ("param fetch", "download every parameter"),
    ("param set NAME VALUE", "set a parameter (checked, echo confirmed)"),
    ("param show [PATTERN]", "filter the parameter list"),
    ("param load FILE", "load a parameter file and review the differences"),
    ("param save FILE", "save the vehicle's parameters to a file"),
    ("screen fly|plan|health|params", "switch screen"),
    ("estimator next|autopilot|companion|N", "follow one of the vehicle's estimators (F6: the next): the fly screen's "
     "attitude and position, the health screen's details"),
    ("help", "this list"),
)

#: Command-line completions offered as you type (MAVProxy-style verbs and common forms).
COMPLETIONS: tuple[str, ...] = (
    "arm", "disarm", "takeoff", "land", "rtl", "auto", "hold", "loiter",
    "mode mission", "mode hold", "mode rtl", "mode land", "mode posctl", "mode altctl", "mode manual",
    "mission start", "wp load ", "wp save ", "wp upload", "wp download", "wp list", "wp clear", "wp set ",
    "wp changealt ", "fence circle ", "fence square ", "fence clear", "rally add", "rally clear",
    "fence move ", "fence insert ", "fence delete ", "fence in ", "fence out ", "fence toggle ", "fence radius ",
    "rally move ", "rally alt ", "rally delete ", "param fetch", "param set ", "param show ", "param load ", "param save ",
    "screen fly", "screen plan", "screen health", "screen params", "estimator next", "estimator autopilot",
    "estimator companion", "help",
)


class CommandError(ValueError):
    """A command line that cannot be run; the message says why."""


@dataclass(frozen=True)
class Command:
    """A parsed command line.

    Attributes:
        action: What to do, e.g. ``"set_mode"``, ``"wp_load"``.
        text: The canonical command text, shown in confirmations.
        mode: PX4 mode display name for ``set_mode`` (``groundnav.model.modes``: MISSION, HOLD, RTL...).
        path: File path for load/save actions.
        name: Parameter name, filter pattern or screen name.
        value: Numeric argument (altitude m, item index, parameter value, latitude); NaN if none.
        value2: Second numeric argument (the longitude of `fence move`); NaN if none.
        first: First item of a range (``wp changealt``).
        last: Last item of a range (``wp changealt``).
    """

    action: str
    text: str
    mode: str = ""
    path: str = ""
    name: str = ""
    value: float = math.nan
    value2: float = math.nan
    first: int = -1
    last: int = -1

    @property
    def moves_motors(self) -> bool:
        """True when running this command can start, stop or redirect the motors."""
        return self.action in MOTOR_ACTIONS


def _number(word: str, what: str) -> float:
    try:
        value = float(word)
    except ValueError:
        raise CommandError(f"{what} must be a number, got {word!r}") from None
    if not math.isfinite(value):
        raise CommandError(f"{what} must be finite, got {word!r}")
    return value


def _index(word: str, what: str) -> int:
    value = _number(word, what)
    if value != int(value) or value < 0:
        raise CommandError(f"{what} must be a whole number >= 0, got {word!r}")
    return int(value)


def _need(words: list[str], n: int, usage: str) -> None:
    if len(words) != n:
        raise CommandError(f"usage: {usage}")


def _mode_command(word: str) -> Command:
    try:
        mode = mode_from_name(word).name
    except ValueError as exc:
        raise CommandError(str(exc)) from None
    return Command("set_mode", f"mode {mode}", mode=mode)


def _wp(words: list[str]) -> Command:
    if not words:
        raise CommandError("usage: wp load|save|upload|download|clear|set|changealt ...")
    sub, rest = words[0].lower(), words[1:]
    if sub in ("load", "save"):
        _need(rest, 1, f"wp {sub} FILE")
        return Command(f"wp_{sub}", f"wp {sub} {rest[0]}", path=rest[0])
    if sub in ("upload", "write", "send"):
        _need(rest, 0, "wp upload")
        return Command("wp_upload", "wp upload")
    if sub in ("download", "list", "read"):
        _need(rest, 0, "wp download")
        return Command("wp_download", "wp download")
    if sub == "clear":
        _need(rest, 0, "wp clear")
        return Command("wp_clear", "wp clear")
    if sub == "set":
        _need(rest, 1, "wp set N")
        n = _index(rest[0], "item N")
        return Command("wp_set", f"wp set {n}", value=float(n))
    if sub == "changealt":
        _need(rest, 3, "wp changealt FIRST LAST ALT_M")
        first, last = _index(rest[0], "FIRST"), _index(rest[1], "LAST")
        if last < first:
            raise CommandError(f"LAST ({last}) must be >= FIRST ({first})")
        alt = _number(rest[2], "ALT_M")
        return Command("wp_changealt", f"wp changealt {first} {last} {alt:g}", value=alt, first=first, last=last)
    raise CommandError(f"unknown wp command {sub!r}")


def _param(words: list[str]) -> Command:
    if not words:
        raise CommandError("usage: param fetch|set|show|load|save ...")
    sub, rest = words[0].lower(), words[1:]
    if sub in ("fetch", "download"):
        _need(rest, 0, "param fetch")
        return Command("param_fetch", "param fetch")
    if sub == "set":
        _need(rest, 2, "param set NAME VALUE")
        name = rest[0].upper()
        return Command("param_set", f"param set {name} {rest[1]}", name=name, value=_number(rest[1], "VALUE"))
    if sub == "show":
        if len(rest) > 1:
            raise CommandError("usage: param show [PATTERN]")
        pattern = rest[0] if rest else ""
        return Command("param_show", f"param show {pattern}".strip(), name=pattern)
    if sub in ("load", "save"):
        _need(rest, 1, f"param {sub} FILE")
        return Command(f"param_{sub}", f"param {sub} {rest[0]}", path=rest[0])
    raise CommandError(f"unknown param command {sub!r}")


def _fence_rally(verb: str, words: list[str]) -> Command:
    sub = words[0].lower() if words else ""
    if sub == "clear" and len(words) == 1:
        return Command(f"{verb}_clear", f"{verb} clear")
    if verb == "rally" and sub == "add" and len(words) <= 2:
        alt = _number(words[1], "ALT_M") if len(words) == 2 else math.nan
        return Command("rally_add", " ".join(["rally", *words]), value=alt)
    if verb == "fence" and sub in ("circle", "square") and len(words) in (2, 3):
        size = _number(words[1], "RADIUS_M" if sub == "circle" else "SIDE_M")
        if not size > 0:
            raise CommandError(f"the {sub} size must be > 0 m, got {words[1]!r}")
        if len(words) == 3 and words[2].lower() not in ("in", "out"):
            raise CommandError(f"fence {sub}: expected in or out, got {words[2]!r}")
        zone = "out" if len(words) == 3 and words[2].lower() == "out" else "in"
        return Command("fence_zone", f"fence {sub} {size:g} {zone}", name=sub, mode=zone, value=size)
    edit = _FENCE_EDITS.get((verb, sub))
    if edit is not None:
        usage, numbers = edit
        _need(words, 2 + len(numbers), f"{verb} {sub} {usage}")
        values = [_number(w, what) for w, what in zip(words[2:], numbers)]
        return Command(f"{verb}_edit", " ".join([verb, sub, words[1].upper(), *(f"{v:g}" for v in values)]),
                       mode=sub, name=words[1].upper(), value=values[0] if values else math.nan,
                       value2=values[1] if len(values) > 1 else math.nan)  # fmt: skip
    if verb == "fence":
        usage = ("fence circle RADIUS_M [in|out] | fence square SIDE_M [in|out] | fence clear | "
                 "fence move|insert|delete|in|out|toggle|radius REF ...")  # fmt: skip
    else:
        usage = "rally add [ALT_M] | rally clear | rally move|alt|delete REF ..."
    raise CommandError(f"usage: {usage}")


#: (verb, sub-command) -> (usage after the verb and sub-command, names of its numbers after REF).
_FENCE_EDITS: dict[tuple[str, str], tuple[str, tuple[str, ...]]] = {
    ("fence", "move"): ("REF LAT LON", ("LAT", "LON")),
    ("fence", "insert"): ("REF", ()),
    ("fence", "delete"): ("REF", ()),
    ("fence", "in"): ("REF", ()),
    ("fence", "out"): ("REF", ()),
    ("fence", "toggle"): ("REF", ()),
    ("fence", "radius"): ("REF RADIUS_M", ("RADIUS_M",)),
    ("rally", "move"): ("REF LAT LON", ("LAT", "LON")),
    ("rally", "alt"): ("REF ALT_M", ("ALT_M",)),
    ("rally", "delete"): ("REF", ()),
}


def parse_command(line: str) -> Command:
    """Parse one command line.

    Args:
        line: The text typed after ``:``, e.g. ``"wp load missions/loop.plan"``.

    Returns:
        The typed command.

    Raises:
        CommandError: Unknown verb, missing or malformed argument.
    """
    try:
        words = shlex.split(line)
    except ValueError as exc:
        raise CommandError(f"cannot split command line: {exc}") from None
    if not words:
        raise CommandError("empty command")
    verb, rest = words[0].lower(), words[1:]
    if verb == "arm":
        if rest not in ([], ["throttle"]):
            raise CommandError("usage: arm [throttle]")
        return Command("arm", "arm")
    if verb == "disarm":
        _need(rest, 0, "disarm")
        return Command("disarm", "disarm")
    if verb == "mode":
        _need(rest, 1, "mode NAME")
        return _mode_command(rest[0])
    if verb == "takeoff":
        if len(rest) > 1:
            raise CommandError("usage: takeoff [ALT_M]")
        if rest:
            alt = _number(rest[0], "ALT_M")
            if alt <= 0:
                raise CommandError(f"ALT_M must be > 0, got {rest[0]!r}")
            return Command("takeoff", f"takeoff {alt:g}", value=alt)
        return Command("takeoff", "takeoff")
    if verb in ("rtl", "land", "hold", "loiter", "auto"):
        _need(rest, 0, verb)
        return _mode_command(verb)
    if verb == "mission":
        if rest != ["start"]:
            raise CommandError("usage: mission start")
        return Command("mission_start", "mission start")
    if verb == "wp":
        return _wp(rest)
    if verb == "param":
        return _param(rest)
    if verb in ("fence", "rally"):
        return _fence_rally(verb, rest)
    if verb == "screen":
        _need(rest, 1, "screen fly|plan|health|params")
        if rest[0].lower() not in SCREENS:
            raise CommandError(f"unknown screen {rest[0]!r}; known: {', '.join(SCREENS)}")
        return Command("screen", f"screen {rest[0].lower()}", name=rest[0].lower())
    if verb == "estimator":
        _need(rest, 1, "estimator next|autopilot|companion|COMPONENT")
        which = rest[0].lower()
        if which not in ("next", "autopilot", "companion") and not which.isdigit():
            raise CommandError(f"unknown estimator {rest[0]!r}; known: next, autopilot, companion or a component id")
        return Command("estimator", f"estimator {which}", name=which)
    if verb in ("help", "?"):
        return Command("help", "help")
    raise CommandError(f"unknown command {verb!r}; type help for the list")
