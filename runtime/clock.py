"""Clocks the runtime reads time from, injected so tests never sleep.

The daemon, the simulator and the safety monitor all ask one ``Clock`` for
"now" in seconds. Production uses :class:`MonotonicClock` (immune to wall
clock jumps, starting near 0 so traces read well); tests and ``tether
schedule`` use :class:`ManualClock`, which moves only when told to, so a run
is deterministic and faster than real time (the idea of trio's MockClock).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Protocol

from tether.model.errors import TetherError


class ClockError(TetherError, ValueError):
    """A manual clock was asked to run backwards or by a non-finite amount."""


class Clock(Protocol):
    """Anything that says what time it is, in seconds, never decreasing."""

    def now(self) -> float:
        """Seconds since the clock's origin."""
        ...


class ManualClock:
    """A clock that stands still until advanced; starts at 0.0."""

    __slots__ = ("_now",)

    def __init__(self, start: float = 0.0) -> None:
        if not math.isfinite(start):
            raise ClockError(f"clock start must be finite, got {start!r}")
        self._now = float(start)

    def now(self) -> float:
        return self._now

    def advance(self, dt: float) -> float:
        """Move forward by dt >= 0 seconds; returns the new time."""
        if not (math.isfinite(dt) and dt >= 0.0):
            raise ClockError(f"a clock advances by a finite dt >= 0, got {dt!r}")
        self._now += dt
        return self._now

    def set(self, t: float) -> None:
        """Jump to t; time never runs backwards, so t >= now()."""
        if not (math.isfinite(t) and t >= self._now):
            raise ClockError(f"cannot set the clock to {t!r}: it is already {self._now!r}")
        self._now = float(t)

    def __repr__(self) -> str:
        return f"ManualClock(now={self._now!r})"


class MonotonicClock:
    """Real time from a monotonic source, offset to start near 0.0.

    ``source`` is injectable (default :func:`time.monotonic`) so the offset
    logic itself can be tested without waiting.
    """

    __slots__ = ("_origin", "_source")

    def __init__(self, source: Callable[[], float] = time.monotonic) -> None:
        self._source = source
        self._origin = source()

    def now(self) -> float:
        return self._source() - self._origin

    def __repr__(self) -> str:
        return f"MonotonicClock(now={self.now():.6f})"


class EpochClock:
    """Seconds since a recorded origin, on the wall clock, never decreasing.

    The daemon's time: its journal stores the origin, so the trace's times
    go on across restarts. The wall clock may be stepped (NTP); the clock
    then holds still until the wall catches up rather than run backwards.
    ``source`` is injectable for tests."""

    __slots__ = ("_origin", "_source", "_last")

    def __init__(self, origin: float, source: Callable[[], float] = time.time) -> None:
        if not math.isfinite(origin):
            raise ClockError(f"clock origin must be finite, got {origin!r}")
        self._origin = origin
        self._source = source
        self._last = 0.0

    def now(self) -> float:
        self._last = max(self._last, self._source() - self._origin)
        return self._last

    def __repr__(self) -> str:
        return f"EpochClock(now={self.now():.6f})"

