"""The controller seam: the one place that knows about motion hardware.

The daemon sends each module a whole multi-segment path in one transaction
(the low-level controller buffers it, paper §7), asks where modules are, and
learns which motions have finished. :class:`Controller` is that vocabulary;
the kinematic simulator implements it (tether.runtime.drivers.simulated).

The daemon talks to a controller through :class:`Driver`, the one async
seam: one round trip per control cycle (:meth:`Driver.sync`: the motions
that ended, where every module is and what it is executing), whole paths
to execute, a stop. Two drivers implement it: the simulator in the daemon's
own process (tether.runtime.drivers.local) and the simulator as a process
of its own, ``tether sim``, reached over a local socket
(tether.runtime.drivers.remote), which keeps modules moving while the
daemon restarts. A driver for real hardware goes beside them.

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


@dataclass(frozen=True, slots=True)
class Running:
    """A path a module is executing, since ``start`` (the daemon's clock)."""

    path: tuple[Point, ...]
    start: float


@dataclass(frozen=True, slots=True)
class Report:
    """One look at the controller: at time ``t`` (the daemon's clock), where
    every module is, the paths under way, and the motions that ended since
    the last report, in the order they ended."""

    t: float
    positions: dict[str, Point]
    running: dict[str, Running]
    completed: tuple[Completion, ...]


class Driver(Protocol):
    """The daemon's async seam to a controller, local or remote."""

    async def sync(self) -> Report:
        """Positions, paths under way, and the motions that ended since the last sync."""
        ...

    async def execute(self, module_id: str, path_points: Sequence[Sequence[float]], profile: Profile,
                      start: float) -> None:
        """Start a buffered path, time-stamped ``start`` (a moment ago at most)."""
        ...

    async def stop(self, module_id: str | None = None) -> None:
        """Stop one module (or all) at once."""
        ...

    async def inject(self, module_id: str, kind: str, rate: Sequence[float] = (0.0, 0.0)) -> None:
        """A simulated fault (drift, stall); real hardware refuses."""
        ...

    async def close(self) -> None:
        ...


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
