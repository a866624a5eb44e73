"""Checks of single design fields.

Each bad value raises a :class:`~fabgen.errors.DesignError` that names the
field, what it may be (its range, its choices) and what it got, quoting at most
:attr:`Limits.quoted_chars` characters of it. No check walks into a container
it was not asked about, and none converts a number before comparing it with
its range (an integer of 400 digits does not fit a float).
"""

from __future__ import annotations

import math
import re
from dataclasses import fields
from enum import Enum
from typing import Any, Iterable, TypeVar

from ..errors import DesignError
from .records import LIMITS, NON_NEGATIVE

NAME_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")
_PLAIN_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
E = TypeVar("E", bound=Enum)


def quoted(text: str) -> str:
    """``repr`` of at most 60 characters of ``text``, saying how long it was when cut."""
    more = "" if len(text) <= LIMITS.quoted_chars else f"… ({len(text)} characters)"
    return f"{text[: LIMITS.quoted_chars]!r}{more}"


def shown(value: Any) -> str:
    """``value`` for a message: its kind and at most 60 characters of it, on one line."""
    if value is None:
        return "nothing"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        digits = str(value)
        more = "" if len(digits) <= LIMITS.quoted_chars else f"… ({len(digits)} digits)"
        return f"{digits[: LIMITS.quoted_chars]}{more}"
    if isinstance(value, float):
        return repr(value)  # 7.0 stays a float, 1e+300 and nan read as they are
    if isinstance(value, str):
        return f"text {quoted(value)}"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    return type(value).__name__


def key_text(key: Any) -> str:
    """A mapping key as part of a field path (quoted when it is not a plain word)."""
    if isinstance(key, str) and _PLAIN_KEY.fullmatch(key) and len(key) <= LIMITS.quoted_chars:
        return key
    return quoted(key) if isinstance(key, str) else shown(key)


def mapping(value: Any, where: str, allowed: tuple[str, ...]) -> dict:
    """A mapping whose keys are all in ``allowed`` (nothing reads as an empty one)."""
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise DesignError(where, f"must be a mapping, got {shown(value)}")
    for key in value:
        if key not in allowed:
            field = f"{where}.{key_text(key)}" if where else key_text(key)
            raise DesignError(field, f"unknown field; expected one of {', '.join(allowed)}")
    return value


def number(value: Any, where: str, low: float, high: float, *, low_open: bool = False,
           unit: str = "") -> float:
    """A number in ``[low, high]`` (``(low, high]`` with ``low_open``) as a float."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise DesignError(where, f"must be a number, got {shown(value)}")
    inside = (low < value if low_open else low <= value) and value <= high  # NaN is never inside
    try:
        inside = inside and math.isfinite(value)  # an int too large for a float raises here
    except OverflowError:
        inside = False
    if not inside:
        raise DesignError(where, f"must be {range_text(low, high, low_open, unit)}, got {shown(value)}")
    return float(value)


def range_text(low: float, high: float, low_open: bool = False, unit: str = "") -> str:
    """``from 0.01 to 500 mm``, ``> 0 and at most 50``, or ``a finite number``."""
    if math.isinf(low) and math.isinf(high):
        return "a finite number"
    if low_open:
        return f"> {low:g} and at most {high:g}{unit}"
    return f"from {low:g} to {high:g}{unit}"


def count(value: Any, where: str, low: int, high: int, what: str) -> int:
    """A whole number of ``what`` in ``[low, high]``."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise DesignError(where, f"must be a number of {what}, got {shown(value)}")
    if not low <= value <= high:
        raise DesignError(where, f"must be from {low} to {high} {what}, got {shown(value)}")
    return value


def choice(value: Any, where: str, options: Iterable[E]) -> E:
    """One of ``options`` (a text enum, or some of its members), given by its value."""
    members = {member.value: member for member in options}
    if not isinstance(value, str) or value not in members:
        got = quoted(value) if isinstance(value, str) else shown(value)
        raise DesignError(where, f"must be one of {', '.join(members)}, got {got}")
    return members[value]


def name(value: Any, where: str) -> str:
    """A name that becomes a folder or file name: letters, digits, '.', '_', '-'."""
    if isinstance(value, str) and len(value) > LIMITS.name_chars and NAME_RE.fullmatch(value):
        raise DesignError(where, (f"must be at most {LIMITS.name_chars} characters (it names "
                                  f"folders and files), got {len(value)}"))
    if not isinstance(value, str) or not NAME_RE.fullmatch(value):
        raise DesignError(where, ("must be a name of letters, digits, '.', '_' or '-' that starts "
                                  f"with a letter or digit, got {shown(value)}"))
    return value


def length(value: Any, where: str, key: str) -> float:
    """A length in mm: positive, or also 0 for the fields of :data:`NON_NEGATIVE`."""
    low, high = LIMITS.clearance_mm if key in NON_NEGATIVE else LIMITS.length_mm
    return number(value, where, low, high, unit=" mm")


def record(cls, base, raw: Any, where: str):
    """A copy of frozen record ``base`` with the lengths given in ``raw`` replaced."""
    names = tuple(f.name for f in fields(cls))
    raw = mapping(raw, where, names)
    values = {n: getattr(base, n) for n in names}
    for key, value in raw.items():
        values[key] = length(value, f"{where}.{key}", key)
    return cls(**values)
