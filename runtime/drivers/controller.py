"""The controller seam: the one place that knows about motion hardware.

The daemon sends each module a whole multi-segment path in one transaction
(the low-level controller buffers it, paper §7), asks where modules are, and
learns which motions have finished. :class:`Controller` is that vocabulary;
drivers implement it (tether.runtime.drivers.simulated: the kinematic
simulator; a driver for real hardware, or for the simulator in a process of
its own, goes beside it).

Every motion ends exactly once: either it finishes (reported with its
kinematic finish time, not the time somebody happened to poll) or it is
stopped (reported with the stop time and ``stopped=True``). A module whose
motion has finished is at rest and may be sent a new path before the
completion has been polled; the completion is not lost.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

from tether.model.errors import TetherError
from tether.model.kinematics import Point, Profile


class ControllerError(TetherError):
    """The controller refused a command; nothing was sent to any module."""


class UnknownModuleError(ControllerError, KeyError):
    """No module has that id."""

    def __str__(self) -> str:  # KeyError would show the repr of the message
        return str(self.args[0])


class ModuleMovingError(ControllerError):
    """The module is still executing a path; stop it or wait for completion."""


class BadPathError(ControllerError, ValueError):
    """The path is empty, malformed, or does not start where the module is."""


@dataclass(frozen=True, slots=True)
class Completion:
    """A motion that ended: where the module came to rest, and when.

    ``t`` is the kinematic finish time (or the stop time when ``stopped``),
    on the controller's clock.
    """

    module_id: str
    at: Point
    t: float
    stopped: bool = False


class Controller(Protocol):
    """What the daemon may ask of motion hardware, and nothing more."""

    def execute(self, module_id: str, path_points: Sequence[Sequence[float]], profile: Profile,
                start: float | None = None) -> None:
        """Start a buffered path at the module's current position, now or at
        the time-stamp ``start`` (the decision's time, a moment ago)."""
        ...

    def positions(self) -> dict[str, Point]:
        """Every module's position now."""
        ...

    def position(self, module_id: str) -> Point:
        """One module's position now."""
        ...

    def moving(self, module_id: str) -> bool:
        """True while the module is executing a path."""
        ...

    def poll_completed(self) -> list[Completion]:
        """Motions that ended since the last poll, in the order they ended."""
        ...

    def stop(self, module_id: str | None = None) -> None:
        """Stop one module (or all) at once, where it is now."""
        ...
