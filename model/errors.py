"""The root of every exception tether raises for misuse.

Expected outcomes (no path, a rejected request) are values, never exceptions.
Exceptions are for input that cannot be understood (a malformed scenario, a
bad acceleration profile) and for calling the model wrongly. Every one of
them derives from :class:`TetherError`, so a shell (the CLI, the daemon) can
catch one class at its seam and turn it into a clear message.
"""

from __future__ import annotations


class TetherError(Exception):
    """Root of tether's exceptions."""


class ScenarioError(TetherError, ValueError):
    """A scenario document (or one of its parts) is not valid.

    ``field`` is the JSON path of the offending value (``modules[2].cable``),
    ``value`` the value found there, ``message`` what is wrong with it.
    """

    def __init__(self, field: str, value: object, message: str) -> None:
        self.field = field
        self.value = value
        self.message = message
        super().__init__(f"{field}: {message} (got {_show(value)})")


class ProfileError(ScenarioError):
    """An acceleration profile that no controller could execute."""


def _show(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."
