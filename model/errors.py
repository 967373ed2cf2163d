"""The root of every exception tether raises for misuse.

Expected outcomes (no path, a rejected request) are values, never exceptions.
Exceptions are for input that cannot be understood (a malformed scenario, a
bad acceleration profile), for calling the model wrongly, and for the model
finding that it broke one of its own rules (:class:`InternalError`, a bug). Every one of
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


class InternalError(TetherError):
    """tether broke one of its own rules: a bug, never the input's fault.

    The message names the rule (a spec action that was not enabled, an
    invariant). A shell reports it apart from bad input (the CLI: exit 3)."""


def _show(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."
