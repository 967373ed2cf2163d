"""The scheduler's one window onto geometry (docs/design.md §5).

The scheduler never touches contours or grids. It describes where every
other module is taken to be (a placement per module: standing somewhere, or
sweeping a path) and asks four questions: plan a path, is this planned path
free, which modules does this path hit, where should this module go to get
out of the way. :class:`ContourGeometry` answers them with the obstacle
contours of §4 (the runtime's implementation); the conformance tests answer
them with a grid geometry that mirrors the TLA+ specification.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Protocol

from tether.model.contour import merge
from tether.model.cspace import Obstacle, Placement, Sweep, View, path_clear, view
from tether.model.kinematics import Profile
from tether.model.planner import Plan, plan
from tether.model.tolerance import LENGTH
from tether.model.world import Module, Point, Rect, Workspace

Placements = Mapping[str, Placement]
_MEMO_SIZE = 1024


class Geometry(Protocol):
    """What the scheduler may ask of geometry. Placements cover the *other* modules."""

    def inside(self, module: str, at: Point) -> bool:
        """The module's footprint at ``at`` lies inside the workspace."""

    def plan(self, module: str, start: Point, goal: Point, placements: Placements,
             straight_line: bool = False) -> Plan:
        """A path from start to goal avoiding the placements, or why there is none."""

    def path_free(self, module: str, path: Sequence[Point], placements: Placements) -> bool:
        """The module moving along ``path`` touches none of the placements."""

    def hits(self, module: str, path: Sequence[Point], placements: Placements) -> tuple[str, ...]:
        """The placed modules that the module moving along ``path`` would hit."""

    def clash(self, module: str, at: Point, other: str, other_at: Point) -> bool:
        """The two modules could not stand at these places at once (their
        shadows overlap)."""

    def displacement(self, module: str, at: Point, placements: Placements,
                     clear: Sequence[tuple[str, Sweep]], fixed: Placements) -> Point | None:
        """A good place to displace the module to (§3.3.1 step 3): the nearest,
        retracting along its own cable first, that is clear of the swept
        regions in ``clear`` and of the modules as placed, and that the module
        can reach around the ``fixed`` modules (those that cannot be displaced
        in turn). Failing that, the nearest such place clear of the fixed
        modules only (the others there are displaced in turn). None when
        there is no such place."""


@dataclass(frozen=True, slots=True)
class ContourGeometry:
    """Geometry by obstacle contours (§4): exact, O(n log n) per question.

    Views are memoised by (module, placements): the scheduler asks several
    questions of one world in a row (plan, then which modules a path hits,
    then the same again on the next control cycle while nothing changed).
    The memo is a pure function's cache: same question, same answer.
    """

    workspace: Workspace
    modules: Mapping[str, Module]
    profile: Profile
    _memo: dict = field(default_factory=dict, repr=False, compare=False)
    _parts: dict = field(default_factory=dict, repr=False, compare=False)   # per module: view()'s memo
    _shadows: dict = field(default_factory=dict, repr=False, compare=False)  # (module, place) -> shadow

    def _view(self, module: str, placements: Placements, extra: Sequence[tuple[str, Sweep]] = ()) -> View:
        key = _key(module, placements, extra)
        memo = self._memo
        found = memo.pop(key, None)
        if found is None:
            if len(memo) >= _MEMO_SIZE:   # least recently used out (dicts keep insertion order)
                del memo[next(iter(memo))]
            found = self._build(module, placements, extra)
        memo[key] = found
        return found

    def _build(self, module: str, placements: Placements, extra: Sequence[tuple[str, Sweep]]) -> View:
        mods = self.modules
        obstacles = [Obstacle(mods[mid], pl) for mid, pl in placements.items() if mid != module]
        obstacles.extend(Obstacle(mods[mid], sw) for mid, sw in extra if mid != module)
        return view(self.workspace, mods[module], obstacles, self._parts_of(module))

    def _parts_of(self, module: str) -> dict:
        """view()'s memo of the obstacles' contributions for one planning module."""
        parts = self._parts.setdefault(module, {})
        if len(parts) >= 4 * _MEMO_SIZE:
            parts.clear()
        return parts

    def inside(self, module: str, at: Point) -> bool:
        return self.modules[module].fits(self.workspace, at)

    def plan(self, module: str, start: Point, goal: Point, placements: Placements,
             straight_line: bool = False) -> Plan:
        return plan(self._view(module, placements), start, goal, self.profile, straight_line=straight_line)

    def path_free(self, module: str, path: Sequence[Point], placements: Placements) -> bool:
        # A view of this world already built answers at once; otherwise the
        # obstacles are asked one by one, and no view is built for a world
        # (moves in progress, their paths shrinking) that will not recur.
        found = self._memo.get(_key(module, placements))
        if found is not None:
            return found.path_free(path)
        mods = self.modules
        return path_clear(self.workspace, mods[module], [Obstacle(mods[mid], pl) for mid, pl in placements.items()],
                          path, self._parts_of(module))

    def hits(self, module: str, path: Sequence[Point], placements: Placements) -> tuple[str, ...]:
        return self._view(module, placements).hits(path)

    def clash(self, module: str, at: Point, other: str, other_at: Point) -> bool:
        return self._shadow(module, at).overlaps(self._shadow(other, other_at))

    def _shadow(self, module: str, at: Point) -> Rect:
        key = (module, at)
        found = self._shadows.get(key)
        if found is None:
            if len(self._shadows) >= 16 * _MEMO_SIZE:
                self._shadows.clear()
            found = self._shadows[key] = self.modules[module].shadow(self.workspace, at)
        return found

    def displacement(self, module: str, at: Point, placements: Placements,
                     clear: Sequence[tuple[str, Sweep]], fixed: Placements) -> Point | None:
        # Reachable around the fixed modules: exactly when plan() would find a
        # path there (§5: the place is free, and the contour does not drop
        # below the lowest centre between here and there), asked of one
        # running minimum instead of one plan per candidate place.
        v = self._view(module, fixed)
        s = v.centre(at)
        if not v.reachable(s) or s[1] > v.contour.value_at(s[0]) + LENGTH:
            return None
        low = v.contour.minimum_from(s[0])
        floor = v.ymin - LENGTH
        for world in (placements, fixed):
            for place in self._places(module, at, world, clear):
                m = low(v.centre(place)[0])
                if m >= floor or (m >= floor - 2 * LENGTH and self.plan(module, at, place, fixed).found):
                    return place
        return None

    def _places(self, module: str, at: Point, placements: Placements,
                clear: Sequence[tuple[str, Sweep]]) -> list[Point]:
        """Candidate resting places that clear ``placements`` and ``clear``, nearest first.

        Candidates lie beside the contour's breakpoints, where an obstacle's
        notch begins or ends: LENGTH outside the breakpoint, since notches
        are narrowed by LENGTH (tolerance.py), so that a parked module
        touches its neighbour at overlap 0, not at the collision threshold.
        A candidate's height is its contour value (touching from below) or
        the module's own height when that is free; coordinates it shares
        with ``at`` are copied from it (no round trip)."""
        # The world's view is the one the module's own plans use (memoised);
        # the few swept paths to clear come in by one linear merge.
        v = self._view(module, placements)
        c = merge(v.contour, self._view(module, {}, clear).contour) if clear else v.contour
        x, y = v.centre(at)
        lo, hi = v.xmin, v.xmax
        xs = {min(max(b + side, lo), hi) for b in c.xs for side in (-LENGTH, LENGTH)} | {lo, hi}
        xs.discard(x)
        candidates: list[tuple[float, int, Point]] = []
        for k, bx in enumerate(sorted(xs) + [x]):
            own = k == len(xs)   # the module's own x: it only retracts
            top = min(y, c.value_at(min(max(bx, c.lo), c.hi)))
            if top < v.ymin - LENGTH:
                continue
            stays = top >= y      # free at its own height: no retraction
            h = y if stays else max(top, v.ymin)
            # Retracting first: time to retract, then to move across.
            cost = self.profile.segment_time(abs(y - h)) + self.profile.segment_time(abs(bx - x))
            place = v.via(at if own else bx, at if stays else h)
            candidates.append((cost, k, place))
        candidates.sort()
        return [p for _, _, p in candidates]


def _key(module: str, placements: Placements, extra: Sequence[tuple[str, Sweep]] = ()) -> tuple:
    """The view memo's key: the planning module and its world."""
    return (module, frozenset(placements.items()), tuple(extra))
