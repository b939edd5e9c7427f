"""Checks of the Python API's arguments: a wrong type or value is an InputError naming the argument, never a
TypeError or AttributeError from deeper down (numbers follow the scene files' rule, twoview.scene.params)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from .errors import InputError
from .scene.params import typed_value


def _kind(value: Any) -> str:
    return type(value).__name__


def path_argument(name: str, value: Any) -> Path:
    """A path given as str or os.PathLike (not empty)."""
    if isinstance(value, (str, os.PathLike)) and not isinstance(value, bytes):
        path = Path(value)
        if str(value) != "":
            return path
    raise InputError(f"{name} must be a path (a str or pathlib.Path, not empty), got {value!r} ({_kind(value)})")


def int_argument(name: str, value: Any, ge: int, le: int | None = None) -> int:
    """An integer (not a bool, not 2.0) with ``ge <= value <= le``."""
    words = f"an integer at least {ge}" + (f" and at most {le}" if le is not None else "")
    out = typed_value(name, value, int, accepted=words)
    if out < ge or (le is not None and out > le):
        raise InputError(f"{name} must be {words}, got {value!r}")
    return out


def bool_argument(name: str, value: Any) -> bool:
    return typed_value(name, value, bool)


def choice_argument(name: str, value: Any, choices: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in choices:
        raise InputError(f"{name} must be one of {', '.join(choices)}, got {value!r}")
    return value


def strings_argument(name: str, value: Any) -> list[str]:
    """A list or tuple of strings, None for none (a bare string would be read letter by letter: refused)."""
    if value is None:
        return []
    if isinstance(value, (list, tuple)) and all(isinstance(v, str) for v in value):
        return list(value)
    raise InputError(f"{name} must be a list of 'key=value' strings, got {value!r} ({_kind(value)})")


def options_argument(name: str, value: Any) -> dict[str, Any]:
    """A dict with string keys (None: empty)."""
    if value is None:
        return {}
    if isinstance(value, dict) and all(isinstance(k, str) for k in value):
        return dict(value)
    raise InputError(f"{name} must be a dict of options such as {{'potential': 'table'}}, got {value!r} "
                     f"({_kind(value)})")
