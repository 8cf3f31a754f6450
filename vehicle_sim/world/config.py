"""Typed configuration: frozen dataclasses loaded from TOML, validated once.

`load_toml(cls, path)` fills a (nested) frozen dataclass from a TOML file. Tables
map to nested dataclasses, arrays of tables to tuples of dataclasses, arrays to
tuples of numbers. A key the dataclass does not have, a value of the wrong type
or a value its ``__post_init__`` rejects raises `ConfigError` naming the dotted
key and the file. Missing keys keep their defaults.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

from vehicle_sim.files import UnreadableFile, read_settings_toml

T = TypeVar("T")


class ConfigError(ValueError):
    """A configuration value or key is wrong; the message names the key and the source."""


def check(ok: bool, key: str, message: str) -> None:
    """Raise `ConfigError` about ``key`` unless ``ok`` (used by ``__post_init__``)."""
    if not ok:
        raise ConfigError(f"{key}: {message}")


def load_toml(cls: type[T], path: str | Path, table: str | None = None) -> T:
    """Build a ``cls`` instance from a TOML file.

    Args:
        cls: a frozen dataclass type.
        path: the TOML file.
        table: if given, read only this top-level table of the file.

    Returns:
        The validated configuration.

    Raises:
        ConfigError: on an unreadable file, unknown key, wrong type or bad value,
            with the file and the dotted key in the message.
    """
    path = Path(path)
    try:
        data = read_settings_toml(path)
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read: {exc}") from None
    except UnreadableFile as exc:
        raise ConfigError(str(exc)) from None
    prefix = ""
    if table is not None:
        if table not in data or not isinstance(data[table], dict):
            raise ConfigError(f"{path}: missing table [{table}]")
        data = data[table]
        prefix = table + "."
    return from_dict(cls, data, str(path), prefix)


def from_dict(cls: type[T], data: dict[str, Any], source: str = "<dict>", prefix: str = "") -> T:
    """Build a ``cls`` instance from a plain dict (TOML-shaped), see `load_toml`."""
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: '{prefix.rstrip('.') or '<root>'}' must be a table")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        dotted = prefix + key
        if key not in fields:
            known = ", ".join(sorted(fields))
            raise ConfigError(f"{source}: unknown key '{dotted}' (known keys: {known})")
        kwargs[key] = _convert(hints[key], value, source, dotted)
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        key, _, message = str(exc).partition(": ")
        raise ConfigError(f"{source}: bad value for '{prefix}{key}': {message}") from None
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{source}: bad value in '{prefix.rstrip('.') or '<root>'}': {exc}") from None


def _convert(hint: Any, value: Any, source: str, key: str) -> Any:
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        return _convert(inner[0], value, source, key)
    if dataclasses.is_dataclass(hint):
        return from_dict(hint, value, source, key + ".")
    if origin is tuple:
        if not isinstance(value, list):
            raise ConfigError(f"{source}: '{key}' must be an array, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            item_types = [args[0]] * len(value)
        else:
            if len(value) != len(args):
                raise ConfigError(f"{source}: '{key}' must have {len(args)} elements, got {len(value)}")
            item_types = list(args)
        return tuple(_convert(t, v, source, f"{key}[{i}]") for i, (t, v) in enumerate(zip(item_types, value)))
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{source}: '{key}' must be a number, got {value!r}")
        return float(value)
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{source}: '{key}' must be an integer, got {value!r}")
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{source}: '{key}' must be true or false, got {value!r}")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"{source}: '{key}' must be a string, got {value!r}")
        return value
    raise ConfigError(f"{source}: '{key}' has an unsupported type {hint!r}")
