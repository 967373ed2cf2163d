"""The kinematic simulator (paper §7) behind the Controller seam.

For each moving module it keeps the path, the profile and the start time
read from the injected clock, and answers every question from the
closed-form equations of motion in :mod:`tether.model.kinematics` (no
integration, no thread: its state changes only when it is called).

Every motion ends exactly once: either it finishes (reported with its
kinematic finish time, not the time somebody happened to poll) or it is
stopped (reported with the stop time and ``stopped=True``). A module whose
motion has finished is at rest and may be sent a new path before the
completion has been polled; the completion is not lost.

Faults can be injected (:meth:`SimulatedController.inject`), so that the
daemon's safety monitor can be shown to stop the cell: a module that
*drifts* (its reported position slides off its path, or off its place at
rest, at a constant rate, as a slipping motor would) and a module that
*stalls* (it stops where it is and never finishes its path). A stop (the
monitor's reaction) ends both: the module stays where it came to rest.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from tether.model.kinematics import KinematicsError, Motion, Point, Profile
from tether.model.tolerance import same_point
from tether.runtime.clock import Clock
from tether.runtime.drivers.controller import (BadPathError, Completion, ControllerError, ModuleMovingError,
                                               UnknownModuleError)


def _point(value: object, what: str) -> Point:
    """A finite (x, y) as floats, or BadPathError."""
    try:
        x, y = value  # type: ignore[misc]
        if isinstance(x, bool) or isinstance(y, bool):
            raise TypeError
        point = (float(x), float(y))
    except (TypeError, ValueError):
        raise BadPathError(f"{what} must be two numbers, got {value!r}") from None
    if not (math.isfinite(point[0]) and math.isfinite(point[1])):
        raise BadPathError(f"{what} must be finite, got {value!r}")
    return point


class SimulatedController:
    """The kinematic simulator (paper §7) behind the Controller interface.

    A path's first point counts as the module's position when it is within
    the one tolerance (tolerance.same_point): positions after a stop are
    interpolated, so exact float equality would be too brittle.
    """

    def __init__(self, initial_positions: Mapping[str, Sequence[float]], clock: Clock) -> None:
        self._clock = clock
        self._rest: dict[str, Point] = {
            str(m): _point(p, f"initial position of {m!r}") for m, p in initial_positions.items()
        }
        self._motions: dict[str, Motion] = {}
        self._ended: list[Completion] = []
        self._drift: dict[str, tuple[float, float, float, float, float]] = {}   # module -> (since, vx, vy, ox, oy)
        self._stalled: dict[str, Point] = {}                                   # module -> where it froze

    # -- bookkeeping -------------------------------------------------------------

    def _known(self, module_id: str) -> None:
        if module_id not in self._rest:
            raise UnknownModuleError(f"unknown module {module_id!r}")

    def _settle(self) -> float:
        """Retire motions that have finished by now; returns now."""
        now = self._clock.now()
        finished = [m for m, motion in self._motions.items() if motion.done(now) and m not in self._stalled]
        for module_id in sorted(finished, key=lambda m: (self._motions[m].finish_time, m)):
            self._end(module_id, self._motions[module_id].finish_time, stopped=False)
        return now

    def _end(self, module_id: str, t: float, stopped: bool) -> None:
        motion = self._motions.pop(module_id)
        at = self._stalled.pop(module_id, None) or motion.position(t)
        self._rest[module_id] = at
        self._ended.append(Completion(module_id, self._offset(module_id, at, t), t, stopped))

    def _offset(self, module_id: str, at: Point, t: float) -> Point:
        """A drifting module's reported position: where it should be, plus its drift so far."""
        d = self._drift.get(module_id)
        if d is None:
            return at
        since, vx, vy, ox, oy = d
        return (at[0] + ox + vx * (t - since), at[1] + oy + vy * (t - since))

    # -- Controller --------------------------------------------------------------

    def execute(self, module_id: str, path_points: Sequence[Sequence[float]], profile: Profile,
                start: float | None = None) -> None:
        """Start the path, now or at the time-stamp ``start`` (not in the
        future): the daemon's cycle time, so the motion runs exactly as the
        model's Start says, or a restarted daemon's motion under way since
        ``start``. Refuses unknown or moving modules and bad paths."""
        self._known(module_id)
        now = self._settle()
        if module_id in self._motions:
            raise ModuleMovingError(f"module {module_id!r} is moving until t={self._motions[module_id].finish_time:g}")
        if not isinstance(profile, Profile):
            raise ControllerError(f"profile must be a Profile, got {profile!r}")
        if start is not None and not (math.isfinite(start) and start <= now):
            raise ControllerError(f"a path starts now or in the past, not at t={start!r} (now {now!r})")
        points = self._path(module_id, path_points)
        try:
            self._motions[module_id] = Motion(points, now if start is None else start, profile)
        except KinematicsError as error:  # translate at the seam
            raise BadPathError(str(error)) from error

    def _path(self, module_id: str, path_points: Sequence[Sequence[float]]) -> tuple[Point, ...]:
        if isinstance(path_points, (str, bytes)) or len(path_points) == 0:
            raise BadPathError(f"path for {module_id!r} is empty")
        points = tuple(_point(p, f"path point {i}") for i, p in enumerate(path_points))
        here = self._rest[module_id]
        if not same_point(points[0], here):
            raise BadPathError(f"path for {module_id!r} starts at {points[0]}, but the module is at {here}")
        return points

    def positions(self) -> dict[str, Point]:
        now = self._settle()
        return {m: self._position(m, now) for m in self._rest}

    def position(self, module_id: str) -> Point:
        self._known(module_id)
        return self._position(module_id, self._settle())

    def _position(self, module_id: str, now: float) -> Point:
        motion = self._motions.get(module_id)
        if module_id in self._stalled:
            at = self._stalled[module_id]
        else:
            at = self._rest[module_id] if motion is None else motion.position(now)
        return self._offset(module_id, at, now)

    def moving(self, module_id: str) -> bool:
        self._known(module_id)
        self._settle()
        return module_id in self._motions

    def poll_completed(self) -> list[Completion]:
        self._settle()
        return self._hand_over()

    def _hand_over(self) -> list[Completion]:
        """The motions that ended since the last look, once, in the order they
        ended: a motion started in the past (a restart's) may be retired after
        one that ended later (stable: retirement order among equal times)."""
        ended, self._ended = sorted(self._ended, key=lambda c: c.t), []
        return ended

    def stop(self, module_id: str | None = None) -> None:
        """Freeze moving modules where the kinematics puts them now.

        Motions that had already finished are reported as finished, not stopped.
        """
        if module_id is not None:
            self._known(module_id)
        now = self._settle()
        targets = sorted(self._motions) if module_id is None else [module_id]
        for m in targets:
            if m in self._motions:
                self._end(m, now, stopped=True)
        for m in (sorted(self._drift) if module_id is None else [module_id]):
            if m in self._drift:   # a stopped motor slides no further: the offset stays as it is
                since, vx, vy, ox, oy = self._drift[m]
                self._drift[m] = (now, 0.0, 0.0, ox + vx * (now - since), oy + vy * (now - since))

    # -- faults ----------------------------------------------------------------------

    FAULTS = ("drift", "stall")

    def inject(self, module_id: str, kind: str, rate: Sequence[float] = (0.0, 0.0)) -> None:
        """Inject a fault now: ``drift`` (the module's position slides at
        ``rate`` mm/s, off its path or its place) or ``stall`` (the module
        freezes where it is and its motion never finishes)."""
        self._known(module_id)
        now = self._settle()
        if kind == "drift":
            vx, vy = _point(rate, "drift rate")
            old = self._drift.get(module_id)
            ox, oy = (0.0, 0.0) if old is None else (old[3] + old[1] * (now - old[0]), old[4] + old[2] * (now - old[0]))
            self._drift[module_id] = (now, vx, vy, ox, oy)
        elif kind == "stall":
            motion = self._motions.get(module_id)
            if motion is None:
                raise ControllerError(f"module {module_id!r} is at rest: only a moving module can stall")
            self._stalled[module_id] = motion.position(now)
        else:
            raise ControllerError(f"unknown fault {kind!r} (expected one of {', '.join(self.FAULTS)})")

    # -- beyond the Protocol: what the display and the daemon may inspect --------

    def snapshot(self) -> tuple[float, list[Completion], dict[str, Point], dict[str, Motion]]:
        """One look at one instant: now, the motions that ended since the
        last poll (handed over once), every position, the motions under way.
        Every motion that ended by ``now`` is among the completions."""
        now = self._settle()
        return now, self._hand_over(), {m: self._position(m, now) for m in self._rest}, dict(self._motions)

    def running(self) -> dict[str, Motion]:
        """The motions under way (a stalled one included: it never ended)."""
        self._settle()
        return dict(self._motions)

    def motion(self, module_id: str) -> Motion | None:
        """The path a module is executing, or None when it is at rest."""
        self._known(module_id)
        self._settle()
        return self._motions.get(module_id)

    def now(self) -> float:
        return self._clock.now()

    def module_ids(self) -> tuple[str, ...]:
        return tuple(self._rest)
