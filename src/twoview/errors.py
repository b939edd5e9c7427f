"""Error kinds.  The CLI maps each kind to an exit code and a one-line message.

* :class:`InputError` - the user asked for something invalid (exit 2).
* :class:`EngineUnavailable` - an engine cannot be loaded or cannot express a scene (exit 2).
* :class:`EngineError` - an engine failed while running; carries the engine's own message (exit 1).
* :class:`ReadError` - a run directory or trajectory cannot be read (exit 2).
* :class:`UnstableRun` is not raised to the user: a run that blows up ends with
  ``status: "unstable"`` in its summary and the CLI exits with code 3.

Warning kinds (Python's :mod:`warnings`): :class:`PolicyWarning` when a policy changes what was asked for,
:class:`RunWarning` for a finished run's warnings.  Each is shown every time it happens (not only the first
time, as Python shows a repeated warning by default); ``warnings.simplefilter("ignore", twoview.TwoviewWarning)``
silences them.
"""

import os
import sys
import warnings


class TwoviewError(Exception):
    """Base class; ``str(err)`` is a complete one-line message."""

    exit_code = 1


class InputError(TwoviewError):
    exit_code = 2


class EngineUnavailable(TwoviewError):
    exit_code = 2


class EngineError(TwoviewError):
    exit_code = 1


class ReadError(TwoviewError):
    exit_code = 2


class TwoviewWarning(UserWarning):
    """Base class of twoview's warnings (Python's ``warnings``; the CLI prints each as one stderr line)."""


class PolicyWarning(TwoviewWarning):
    """A policy changed what was asked for (e.g. an rk4 scene run with Verlet on LAMMPS); also in summary.json's
    ``notes``."""


class RunWarning(TwoviewWarning):
    """A finished run carries a warning (energy drift, an engine's caveat); also in summary.json's ``warnings``."""



def warn(message: str, category: type[TwoviewWarning]) -> None:
    """``warnings.warn`` pointing at the first caller outside twoview (the notebook cell or script line that
    asked), not at twoview's own code."""
    package = os.path.dirname(os.path.abspath(__file__)) + os.sep
    frame, level = sys._getframe(1), 2
    while frame is not None and frame.f_code.co_filename.startswith(package):
        frame, level = frame.f_back, level + 1
    warnings.warn(message, category, stacklevel=level)


# appended: filters the user sets later (or set before with warnings.filterwarnings) come first
warnings.filterwarnings("always", category=TwoviewWarning, append=True)
