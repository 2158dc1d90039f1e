"""Checks of parsed TOML tables, one small function a rule, shared by every reader.

Each raises InputError with `where` (the table: "top level", "[[links]] 2", ...) and the key,
and says what is allowed: unknown keys, missing keys, wrong types, booleans where a number
goes (TOML's `true` is not 1 kg), names outside the safe pattern, duplicate names.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable

from formats.errors import InputError

# Names that become folder names, file names, C identifiers or column names: a letter or
# digit, then letters, digits, `_` and `-`, at most 64 in all (no `/`, `.`, space or `$`).
NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]{0,63}")
NAME_RULE = "1 to 64 letters, digits, '_' or '-', starting with a letter or digit"
# A parameter's name is a symbol in the equations and a C name: an identifier.
IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,63}")
IDENTIFIER_RULE = "a letter, then up to 63 letters, digits or '_'"


def keys(table: dict, where: str, allowed: Iterable[str], required: Iterable[str] = ()) -> None:
    """Every key of `table` among `allowed`, every one of `required` present."""
    allowed = tuple(allowed)
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise InputError(f"{where}: unknown keys {unknown}; allowed: {', '.join(allowed)}")
    missing = [key for key in required if key not in table]
    if missing:
        raise InputError(f"{where}: missing {', '.join(repr(k) for k in missing)}")


def table(value: object, where: str) -> dict:
    if not isinstance(value, dict):
        raise InputError(f"{where} must be a table, got {_kind(value)} {value!r}")
    return value


def tables(value: object, where: str) -> list[dict]:
    """An array of tables (`[[where]]` entries); absent is empty."""
    if value is None:
        return []
    if not isinstance(value, list) or not all(isinstance(t, dict) for t in value):
        raise InputError(f"{where} must be an array of tables ([[{where}]] entries)")
    return value


def text(value: object, where: str) -> str:
    if not isinstance(value, str):
        raise InputError(f"{where} must be text in quotes, got {_kind(value)} {value!r}")
    return value


def number(value: object, where: str) -> float:
    """A finite number; `true`/`false` and text are refused."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(f"{where} must be a number, got {_kind(value)} {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise InputError(f"{where} must be a finite number, got {value!r}")
    return value


def integer(value: object, where: str, least: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise InputError(f"{where} must be a whole number, got {_kind(value)} {value!r}")
    if least is not None and value < least:
        raise InputError(f"{where} must be at least {least}, got {value}")
    return value


def name(value: object, where: str, pattern: re.Pattern = NAME, rule: str = NAME_RULE) -> str:
    """A name that is safe as a folder, file, column or C name."""
    value = text(value, where)
    if not pattern.fullmatch(value):
        raise InputError(f"{where} {value!r} is not a valid name: {rule}")
    return value


def unique(names: Iterable[str], where: str) -> None:
    """No name twice among `names`."""
    seen: set[str] = set()
    for item in names:
        if item in seen:
            raise InputError(f"{where}: the name {item!r} is used twice; names must differ")
        seen.add(item)


def _kind(value: object) -> str:
    return {bool: "a boolean", str: "text", int: "an integer", float: "a number",
            dict: "a table", list: "an array"}.get(type(value), type(value).__name__)
