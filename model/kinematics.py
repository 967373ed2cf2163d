"""Closed-form kinematics of straight segments and buffered paths (paper §7).

Theory of operation. A profile is pairs ``(a_i, v_i)`` with ``0 = v_0 < v_1
< ... < v_n``: from rest, accelerate at ``a_i`` while the speed is between
``v_{i-1}`` and ``v_i``. Stage ``i`` lasts ``t_i = (v_i - v_{i-1}) / a_i``
and covers ``s_i = (v_i^2 - v_{i-1}^2) / (2 a_i)``; ``T_k`` and ``S_k`` are
their prefix sums (precomputed, so every query is O(stages)). The
*acceleration curve* of the profile is

    A(t) = S_{k-1} + v_{k-1} tau + a_k tau^2 / 2,  tau = t - T_{k-1}, in stage k
    A(t) = S_n + v_n (t - T_n)                      after the last stage.

A segment of length ``d`` starts and ends at rest and is time-symmetric: it
follows ``A`` for ``t_a`` seconds, cruises at ``v_n`` for ``t_c``, and then
mirrors itself, so its distance at time ``t`` is ``A(t)`` before the mirror
point ``t_a + t_c`` and ``d - A(T - t)`` after it, with ``T = 2 t_a + t_c``.
If ``d >= 2 S_n`` it reaches ``v_n``: ``t_a = T_n``, ``t_c = (d - 2 S_n) /
v_n``. Otherwise it turns back at the midpoint: ``t_a = A^-1(d / 2)``, which
inside stage ``k`` solves the quadratic above, ``tau = 2 h / (v_{k-1} +
sqrt(v_{k-1}^2 + 2 a_k h))`` with ``h = d / 2 - S_{k-1}`` (the form without
cancellation), and ``t_c = 0``.

A path is a sequence of via points; every via point is a full stop (the
low-level controller buffers the segments and runs them back to back), so a
path's time is the sum of its segments' times and the position along it is
the segment formula applied to the segment in progress.

Distances are clamped stage by stage so that rounding can never make a
module step backwards: positions are monotone in time to the last bit, which
the safety monitor and the scheduler's swept shadows rely on.
"""

from __future__ import annotations

import math
import numbers
from bisect import bisect_right
from collections.abc import Sequence
from dataclasses import dataclass, field

from tether.model.errors import ProfileError, TetherError

Point = tuple[float, float]


class KinematicsError(TetherError, ValueError):
    """A kinematic query was called with an impossible argument (d < 0, no points)."""


# --------------------------------------------------------------------------
# Profile validation


def _is_number(value: object) -> bool:
    """True for real numbers; bool is refused because JSON `true` is no acceleration."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _is_sequence(value: object) -> bool:
    return isinstance(value, Sequence) and not isinstance(value, (str, bytes))


# The physical range of a profile (mm/s^2, mm/s). Below it a move across
# the platen takes days and the simulated run never ends in practice; above
# it nothing moves (a linear motor reaches a few g and a few m/s). Inside it
# every closed form below is a finite float with its full precision: no
# square overflows (v^2 <= 1e10), no stage is a denormal.
ACCELERATION = (1.0, 1e6)   # 1 mm/s^2 (1e-4 g) to 1e6 mm/s^2 (about 100 g)
VELOCITY = (1.0, 1e5)       # 1 mm/s to 100 m/s


def _check_pair(pair: object, where: str) -> tuple[float, float]:
    if not _is_sequence(pair) or len(pair) != 2:
        raise ProfileError(where, pair, "an (acceleration, velocity) pair must be a list of two numbers")
    out = []
    for j, (value, what, unit, (lo, hi)) in enumerate(zip(pair, ("acceleration", "velocity"),
                                                          ("mm/s^2", "mm/s"), (ACCELERATION, VELOCITY))):
        if not _is_number(value):
            raise ProfileError(f"{where}[{j}]", value, f"{what} must be a number")
        try:
            number = float(value)
        except OverflowError:   # an integer too large for a float
            number = math.inf
        if not (lo <= number <= hi):
            raise ProfileError(f"{where}[{j}]", value, f"{what} must be between {lo:g} and {hi:g} {unit}")
        out.append(number)
    return out[0], out[1]


def _check_pairs(pairs: object, field_name: str) -> tuple[tuple[float, float], ...]:
    """Normalise ``pairs`` to float tuples, or raise ProfileError naming the culprit."""
    if not _is_sequence(pairs):
        raise ProfileError(field_name, pairs, "a profile must be a list of (acceleration, velocity) pairs")
    if len(pairs) == 0:
        raise ProfileError(field_name, pairs, "a profile needs at least one (acceleration, velocity) pair")
    checked = tuple(_check_pair(pair, f"{field_name}[{i}]") for i, pair in enumerate(pairs))
    for i in range(1, len(checked)):
        if checked[i][1] <= checked[i - 1][1]:
            raise ProfileError(
                f"{field_name}[{i}][1]", pairs[i][1],
                f"velocities must increase strictly (previous stage ends at {checked[i - 1][1]:g})",
            )
    return checked


# --------------------------------------------------------------------------
# Profile


@dataclass(frozen=True, slots=True)
class Profile:
    """An acceleration profile with its stage prefix sums precomputed.

    Build it with :meth:`from_pairs`, which names the offending field on
    error; direct construction validates too, so a Profile always holds.
    """

    pairs: tuple[tuple[float, float], ...]
    _accels: tuple[float, ...] = field(init=False, repr=False, compare=False)
    _speeds: tuple[float, ...] = field(init=False, repr=False, compare=False)  # v_0 = 0, v_1..v_n
    _times: tuple[float, ...] = field(init=False, repr=False, compare=False)   # T_0 = 0, T_1..T_n
    _dists: tuple[float, ...] = field(init=False, repr=False, compare=False)   # S_0 = 0, S_1..S_n

    def __post_init__(self) -> None:
        pairs = _check_pairs(self.pairs, "profile")
        speeds, times, dists = [0.0], [0.0], [0.0]
        for a, v in pairs:
            v0 = speeds[-1]
            times.append(times[-1] + (v - v0) / a)
            dists.append(dists[-1] + (v - v0) * (v + v0) / (2.0 * a))
            speeds.append(v)
        object.__setattr__(self, "pairs", pairs)
        object.__setattr__(self, "_accels", tuple(a for a, _ in pairs))
        object.__setattr__(self, "_speeds", tuple(speeds))
        object.__setattr__(self, "_times", tuple(times))
        object.__setattr__(self, "_dists", tuple(dists))

    @classmethod
    def from_pairs(cls, pairs: object, field: str = "profile") -> Profile:
        """Validate scenario input; errors are ProfileError(field="profile[i][j]", ...)."""
        return cls(_check_pairs(pairs, field))

    @property
    def max_velocity(self) -> float:
        """v_n, the cruise speed."""
        return self._speeds[-1]

    @property
    def ramp_distance(self) -> float:
        """S_n: distance from rest to cruise speed; segments of 2 S_n or more cruise."""
        return self._dists[-1]

    @property
    def ramp_time(self) -> float:
        """T_n: time from rest to cruise speed."""
        return self._times[-1]

    # -- the acceleration curve A(t) and its inverse --------------------------

    def _ramp_distance_at(self, t: float) -> float:
        """A(t), clamped into its stage so that it is monotone despite rounding."""
        times, dists, speeds = self._times, self._dists, self._speeds
        k = bisect_right(times, t)  # t lies in stage k: T_{k-1} <= t < T_k
        if k > len(self._accels):
            return dists[-1] + speeds[-1] * (t - times[-1])
        tau = t - times[k - 1]
        s = dists[k - 1] + (speeds[k - 1] + 0.5 * self._accels[k - 1] * tau) * tau
        return min(max(s, dists[k - 1]), dists[k])

    def _ramp_velocity_at(self, t: float) -> float:
        """A'(t): the speed t seconds into the acceleration curve."""
        k = bisect_right(self._times, t)
        if k > len(self._accels):
            return self._speeds[-1]
        v = self._speeds[k - 1] + self._accels[k - 1] * (t - self._times[k - 1])
        return min(v, self._speeds[k])

    def _ramp_time_to(self, s: float) -> float:
        """A^-1(s) for 0 <= s <= S_n, solving the stage's quadratic without cancellation."""
        k = bisect_right(self._dists, s)
        if k > len(self._accels):
            return self._times[-1]
        h, v0, a = s - self._dists[k - 1], self._speeds[k - 1], self._accels[k - 1]
        tau = 2.0 * h / (v0 + math.sqrt(v0 * v0 + 2.0 * a * h)) if h > 0.0 else 0.0
        return min(self._times[k - 1] + tau, self._times[k])

    # -- one segment ------------------------------------------------------------

    def _phases(self, d: float) -> tuple[float, float]:
        """(t_a, t_c): time on the acceleration curve and time cruising for length d."""
        if not 0.0 <= d < math.inf:
            raise KinematicsError(f"segment length must be finite and >= 0, got {d!r}")
        if d >= 2.0 * self._dists[-1]:
            return self._times[-1], (d - 2.0 * self._dists[-1]) / self._speeds[-1]
        return self._ramp_time_to(0.5 * d), 0.0

    def segment_time(self, d: float) -> float:
        """Minimum time of a straight segment of length d from rest to rest."""
        ta, tc = self._phases(d)
        return 2.0 * ta + tc

    def distance_at(self, d: float, t: float) -> float:
        """Distance travelled t seconds into a segment of length d, clamped to [0, d]."""
        ta, tc = self._phases(d)
        total = 2.0 * ta + tc
        if t <= 0.0:
            return 0.0
        if t >= total:
            return d
        back = total - t  # time left; the deceleration mirrors the ramp
        if back < ta:
            return d - self._ramp_distance_at(back)
        # Before the mirror point; the cap keeps rounding from overtaking it.
        return min(self._ramp_distance_at(t), d - self._ramp_distance_at(ta))

    def velocity_at(self, d: float, t: float) -> float:
        """Speed t seconds into a segment of length d (0 before and after it)."""
        ta, tc = self._phases(d)
        total = 2.0 * ta + tc
        if t <= 0.0 or t >= total:
            return 0.0
        back = total - t
        return self._ramp_velocity_at(back if back < ta else t)


# --------------------------------------------------------------------------
# Paths: sequences of via points, every one a full stop


def _length(p: Sequence[float], q: Sequence[float]) -> float:
    return math.hypot(q[0] - p[0], q[1] - p[1])


def _require_points(points: Sequence[Sequence[float]]) -> None:
    if len(points) == 0:
        raise KinematicsError("a path needs at least one point")


def _locate(profile: Profile, points: Sequence[Sequence[float]], t: float) -> tuple[int, float, float]:
    """(i, elapsed, d): segment i (points[i] -> points[i+1]) is in progress,
    started ``elapsed`` seconds ago, and has length d. After the end i is the
    index of the last point and d is 0."""
    _require_points(points)
    start = 0.0
    for i in range(len(points) - 1):
        d = _length(points[i], points[i + 1])
        end = start + profile.segment_time(d)
        if t < end:  # same sums as path_time, so t == path_time is "finished"
            return i, t - start, d
        start = end
    return len(points) - 1, t - start, 0.0


def path_time(profile: Profile, points: Sequence[Sequence[float]]) -> float:
    """Total time of a path; zero-length segments take no time."""
    _require_points(points)
    total = 0.0
    for i in range(len(points) - 1):  # a plain loop, not sum(): _locate must add alike
        total += profile.segment_time(_length(points[i], points[i + 1]))
    return total


def segment_index_at(profile: Profile, points: Sequence[Sequence[float]], t: float) -> int:
    """Index i of the segment in progress (points[i] -> points[i+1]) t seconds
    after the path started; len(points) - 1 once the path is finished."""
    return _locate(profile, points, t)[0]


def _point_on(p: Sequence[float], q: Sequence[float], s: float, d: float) -> Point:
    if s <= 0.0:
        return float(p[0]), float(p[1])
    if s >= d:
        return float(q[0]), float(q[1])
    f = s / d
    return p[0] + (q[0] - p[0]) * f, p[1] + (q[1] - p[1]) * f


def position_at(profile: Profile, points: Sequence[Sequence[float]], t: float) -> Point:
    """Position t seconds after the path started: the first point before it,
    the last point after it."""
    i, elapsed, d = _locate(profile, points, t)
    if i == len(points) - 1:
        return float(points[i][0]), float(points[i][1])
    return _point_on(points[i], points[i + 1], profile.distance_at(d, elapsed), d)


def remaining_path(profile: Profile, points: Sequence[Sequence[float]], t: float) -> tuple[Point, ...]:
    """The rest of the path at time t: the current position, then the via
    points not yet reached (the scheduler sweeps a moving obstacle along it).

    Geometry only: a module on it is moving, so its remaining time is
    :func:`remaining_time`, not the path time of this (which restarts from rest
    and is never shorter)."""
    i = segment_index_at(profile, points, t)
    here = position_at(profile, points, t)
    rest = tuple((float(x), float(y)) for x, y in points[i + 1:])
    if rest and rest[0] == here:
        return rest
    return (here,) + rest


def remaining_time(profile: Profile, points: Sequence[Sequence[float]], t: float) -> float:
    """Seconds until a path started t seconds ago comes to its final rest."""
    return max(0.0, path_time(profile, points) - max(t, 0.0))


# --------------------------------------------------------------------------
# Motion: a path in time


def _as_points(points: Sequence[Sequence[float]]) -> tuple[Point, ...]:
    out = []
    for i, p in enumerate(points):
        if not _is_sequence(p) or len(p) != 2 or not all(_is_number(c) for c in p):
            raise KinematicsError(f"point {i} of the path must be two numbers, got {p!r}")
        x, y = float(p[0]), float(p[1])
        if not (math.isfinite(x) and math.isfinite(y)):
            raise KinematicsError(f"point {i} of the path must be finite, got {p!r}")
        out.append((x, y))
    _require_points(out)
    return tuple(out)


@dataclass(frozen=True, slots=True)
class Motion:
    """A path started at ``start`` (seconds, on whatever clock the caller
    uses) with ``profile``: what the simulator keeps per moving module, so a
    position is a pure function of the time asked about (paper §7)."""

    points: tuple[Point, ...]
    start: float
    profile: Profile
    finish_time: float = field(init=False, compare=False)

    def __post_init__(self) -> None:
        points = _as_points(self.points)
        if not isinstance(self.profile, Profile):
            raise KinematicsError(f"motion profile must be a Profile, got {self.profile!r}")
        if not math.isfinite(self.start):
            raise KinematicsError(f"motion start time must be finite, got {self.start!r}")
        object.__setattr__(self, "points", points)
        object.__setattr__(self, "finish_time", self.start + path_time(self.profile, points))

    def position(self, t: float) -> Point:
        """Where the module is at time t."""
        if t >= self.finish_time:
            return self.points[-1]
        return position_at(self.profile, self.points, t - self.start)

    def done(self, t: float) -> bool:
        """True once the module has come to rest at the last point."""
        return t >= self.finish_time

    def remaining(self, t: float) -> tuple[Point, ...]:
        """Current position then the via points still ahead (see remaining_path)."""
        if t >= self.finish_time:
            return (self.points[-1],)
        return remaining_path(self.profile, self.points, t - self.start)
