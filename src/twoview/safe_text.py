"""Checks on every user string that can reach a LAMMPS deck or a file name.

LAMMPS input has a ``shell`` command, joins lines ending in ``&``, substitutes
``$x`` variables and treats ``#``, quotes and ``;``-less newlines specially.  A
title is written only into ``#`` comment lines, but it is still restricted to
one line of characters that have no meaning to the LAMMPS parser, so that no
edit of the deck writer can turn it into a command.
"""

import re

from .errors import InputError

_TITLE_OK = re.compile(r"[A-Za-z0-9 .,:;()\[\]+\-*/=<>^_%!?@|~]*")
_NAME_OK = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")
TITLE_MAX = 200
TITLE_ALLOWED = "letters, digits, spaces and . , : ; ( ) [ ] + - * / = < > ^ _ % ! ? @ | ~"


def check_title(text: str, key: str = "title") -> str:
    """Return ``text`` if it is a safe one-line title, else raise InputError."""
    if not isinstance(text, str):
        raise InputError(f"{key} must be a string, got {type(text).__name__}")
    if len(text) > TITLE_MAX:
        raise InputError(f"{key} is {len(text)} characters long; at most {TITLE_MAX} are accepted")
    if "\n" in text or "\r" in text:
        raise InputError(f"{key} must be a single line (it contains a line break)")
    if not _TITLE_OK.fullmatch(text):
        bad = sorted({c for c in text if not _TITLE_OK.fullmatch(c)})
        shown = " ".join(repr(c) for c in bad)
        raise InputError(f"{key} contains characters that are not accepted: {shown}; accepted: {TITLE_ALLOWED}")
    return text


def check_name(text: str, key: str) -> str:
    """A name used as a file name or identifier: ``[A-Za-z0-9][A-Za-z0-9._-]*``, at most 64 chars."""
    if not isinstance(text, str) or not _NAME_OK.fullmatch(text) or len(text) > 64 or ".." in text:
        raise InputError(
            f"{key} = {text!r} is not accepted: use letters, digits, '.', '_' and '-' "
            "(starting with a letter or digit, at most 64 characters)"
        )
    return text
