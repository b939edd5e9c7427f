"""Typed parameters: declaration, the typing rule of values from files, parsing of ``--set`` text, and error
messages.

A value from a file (or from Python) is taken as it is typed (:func:`typed_value`: ``n = "8"`` is a string,
not a number); only ``--set`` text is parsed (:meth:`Param.parse`).  Every message names the key and says what
is accepted, e.g. ``dt must be a number greater than 0, got -1``.
"""

from __future__ import annotations

import difflib
import math
import numbers
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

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
        """Validate a typed value (from a TOML or JSON file, a Python call or a typed CLI flag): the strict rule of
        :func:`typed_value`, then the bounds, choices and check."""
        fail = InputError(f"{key} must be {self.describe()}, got {shown(value)}")
        out = typed_value(key, value, self.type, accepted=self.describe())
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

    def parse(self, key: str, text: str) -> Any:
        """Convert ``--set`` text (``n=8``, ``dt=0.01``, ``atom_sort=true``) to the declared type, then
        :meth:`coerce` it.  Only text is parsed: a file's ``n = "8"`` goes to :meth:`coerce` and is refused."""
        fail = InputError(f"{key} must be {self.describe()}, got {text!r}")
        if self.type is str:
            return self.coerce(key, text)
        word = text.strip().replace("_", "")
        if not word.isascii():  # int() and float() take other scripts' digits
            raise fail
        if self.type is bool:
            if word.lower() not in ("true", "false", "yes", "no", "1", "0"):
                raise fail
            return self.coerce(key, word.lower() in ("true", "yes", "1"))
        try:
            value = int(word, 10) if self.type is int else float(word)
        except ValueError:
            raise fail from None
        return self.coerce(key, value)


KIND_WORDS = {int: "an integer", float: "a number", str: "a string", bool: "true or false"}


def typed_value(key: str, value: Any, kind: type, *, accepted: str | None = None, error: type = InputError) -> Any:
    """The one typing rule for a value read from a file (scene TOML, JSON records) or given from Python.

    ``kind`` int: an integer (``8``; not ``8.5``, ``"8"`` or ``true``); float: a finite integer or float,
    returned as float (``0.01``, ``1``; not ``"0.01"``, ``true``, ``nan``, ``inf`` or an integer beyond the
    floats); bool: ``true`` or ``false`` only (not ``1`` or ``"yes"``); str: a string.  NumPy scalars count as
    the Python numbers they hold.  Anything else raises ``error`` (InputError; a reader of run directories passes
    ReadError) with one line naming ``key`` and what is accepted (``accepted``, else the kind in words)."""
    want = accepted or KIND_WORDS[kind]
    if kind is bool:
        if isinstance(value, (bool, np.bool_)):
            return bool(value)
    elif kind is int:
        if isinstance(value, numbers.Integral) and not isinstance(value, (bool, np.bool_)):
            return int(value)
    elif kind is float:
        if isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_)):
            try:
                out = float(value)
            except OverflowError:
                out = math.inf
            if math.isfinite(out):
                return out
            raise error(f"{key} must be {want}, got {shown(value)}: not a finite number")
    elif kind is str:
        if isinstance(value, str):
            return value
    else:
        raise TypeError(f"typed_value: no rule for {kind!r}")
    raise error(f"{key} must be {want}, got {shown(value)}")  # repr: a string shows its quotes


def shown(value: Any) -> str:
    """``repr(value)``, shortened beyond 40 characters (a 400-digit integer, a long list) for one-line messages."""
    text = repr(value)
    return text if len(text) <= 40 else f"{text[:24]}... ({len(text)} characters)"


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
