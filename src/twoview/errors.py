"""Error kinds.  The CLI maps each kind to an exit code and a one-line message.

* :class:`InputError` - the user asked for something invalid (exit 2).
* :class:`EngineUnavailable` - an engine cannot be loaded or cannot express a scene (exit 2).
* :class:`EngineError` - an engine failed while running; carries the engine's own message (exit 1).
* :class:`ReadError` - a run directory or trajectory cannot be read (exit 2).
* :class:`UnstableRun` is not raised to the user: a run that blows up ends with
  ``status: "unstable"`` in its summary and the CLI exits with code 3.
"""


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
