"""Typed parameters: declaration, coercion of ``--set`` text, and error messages.

Every message names the key and says what is accepted, e.g.
``dt must be a number greater than 0, got -1``.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from typing import Any, Callable

from ..errors import InputError


@dataclass(frozen=True)
class Param:
    """One declared parameter.

    ``type`` is int, float, str or bool.  ``gt``/``ge`` bound numbers,
    ``choices`` lists accepted strings, ``check`` is an extra validator that
    returns an error text or None.
    """

    type: type
    help: str
    gt: float | None = None
    ge: float | None = None
    le: float | None = None
    choices: tuple[str, ...] | None = None
    check: Callable[[Any], str | None] | None = None

    def describe(self) -> str:
        if self.choices:
            return "one of " + ", ".join(self.choices)
        words = {int: "an integer", float: "a number", str: "a string", bool: "true or false"}[self.type]
        bounds = []
        if self.gt is not None:
            bounds.append(f"greater than {self.gt:g}")
        if self.ge is not None:
            bounds.append(f"at least {self.ge:g}")
        if self.le is not None:
            bounds.append(f"at most {self.le:g}")
        return words + (" " + " and ".join(bounds) if bounds else "")

    def coerce(self, key: str, value: Any) -> Any:
        """Convert ``value`` (TOML value or ``--set`` text) and validate it."""
        fail = InputError(f"{key} must be {self.describe()}, got {value!r}")
        if self.type is bool:
            if isinstance(value, bool):
                out = value
            elif isinstance(value, str) and value.lower() in ("true", "false", "yes", "no", "1", "0"):
                out = value.lower() in ("true", "yes", "1")
            else:
                raise fail
        elif self.type is int:
            if isinstance(value, bool):
                raise fail
            if isinstance(value, int):
                out = value
            elif isinstance(value, str):
                try:
                    out = int(value.strip().replace("_", ""), 10)
                except ValueError:
                    raise fail from None
            else:
                raise fail
        elif self.type is float:
            if isinstance(value, bool):
                raise fail
            try:
                out = float(value)
            except (TypeError, ValueError):
                raise fail from None
            if not math.isfinite(out):
                raise fail
        else:
            if not isinstance(value, str):
                raise fail
            out = value
        if self.type in (int, float):
            if (self.gt is not None and not out > self.gt) or (self.ge is not None and not out >= self.ge) \
                    or (self.le is not None and not out <= self.le):
                raise fail
        if self.choices is not None and out not in self.choices:
            raise fail
        if self.check is not None:
            msg = self.check(out)
            if msg:
                raise InputError(f"{key}: {msg}")
        return out


def unknown_key(key: str, accepted: list[str], where: str) -> InputError:
    close = difflib.get_close_matches(key, accepted, n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return InputError(f"unknown key {key!r} for {where}{hint}; accepted: {', '.join(sorted(accepted))}")


def parse_assignment(text: str) -> tuple[str, str]:
    """Split ``key=value`` from ``--set``."""
    if "=" not in text:
        raise InputError(f"--set expects key=value, got {text!r}")
    key, value = text.split("=", 1)
    key = key.strip()
    if not key:
        raise InputError(f"--set expects key=value, got {text!r}")
    return key, value
