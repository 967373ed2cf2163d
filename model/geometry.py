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

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Protocol

from tether.model.contour import merge
from tether.model.cspace import Obstacle, Placement, Stand, Sweep, View, first_hit, reach, view
from tether.model.kinematics import Profile
from tether.model.planner import Plan, PlanStatus, lowest, plan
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

    def route(self, module: str, start: Point, goal: Point, placements: Placements, fixed: Placements,
              straight_line: bool = False) -> tuple[Plan, tuple[str, ...]]:
        """The displacement search's path for a module that has none around
        everybody (§3.3.1 step 3): the lowest one (retract to the cable edge,
        across, extend; planner.lowest), which hits a subset of what any path
        hits, if it avoids the ``fixed`` modules; with the others in
        ``placements`` it hits. A Plan without a path when it does not."""

    def clash(self, module: str, at: Point, other: str, other_at: Point) -> bool:
        """The two modules could not stand at these places at once (their
        shadows overlap)."""

    def displacement(self, module: str, at: Point, placements: Placements,
                     clear: Sequence[tuple[str, Sweep]], fixed: Placements) -> Point | None:
        """A good place to displace the module to (§3.3.1 step 3): of the
        places clear of the swept regions in ``clear`` and of the ``fixed``
        modules (those that cannot be displaced in turn), that the module
        can reach around the fixed ones, the one whose way there (its
        :meth:`route`) displaces the fewest of the others as placed, then
        the nearest (retracting along its own cable first). So the nearest
        place clear of everybody that the module reaches without displacing
        anybody, if there is one. None when there is no such place."""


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
    _parts: dict = field(default_factory=dict, repr=False, compare=False)   # per kind of planner: view()'s memo
    _shadows: dict = field(default_factory=dict, repr=False, compare=False)  # (module, place) -> shadow
    _reaches: dict = field(default_factory=dict, repr=False, compare=False)  # (planner, module, place) -> reach()

    @classmethod
    def of(cls, scenario) -> ContourGeometry:
        """The geometry of a scenario's world (its memos empty)."""
        return cls(scenario.workspace, {m.id: m for m in scenario.modules}, scenario.profile)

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
        """view()'s memo of the obstacles' contributions for one planning
        module. A contribution depends on the planning module only through
        its frame (its cable edge) and its size (cspace._contribution), so
        planning modules alike in both share one memo: a module that moved
        is costed once per kind of planner, not once per planner."""
        m = self.modules[module]
        parts = self._parts.setdefault((m.cable, m.size), {})
        if len(parts) >= 4 * _MEMO_SIZE:
            parts.clear()
        return parts

    # --- what an answer depends on (docs/design.md §5; Scope) ------------------------

    def scoped(self, scope: Scope) -> Geometry:
        """This geometry, noting in ``scope`` what each answer depends on."""
        return _Scoped(self, scope)

    def depends(self, scope: Scope, module: str, at: Point) -> bool:
        """Whether the module standing at ``at`` could take part in an answer
        noted in ``scope``: its notch meets a stretch noted for another
        planning module."""
        reaches = self._reaches
        for planner, stretches in scope.stretches.items():
            if planner == module:
                continue
            key = (planner, module, at)
            found = reaches.get(key)
            if found is None:
                if len(reaches) >= 16 * _MEMO_SIZE:
                    reaches.clear()
                found = reaches[key] = reach(self._view(planner, {}), Obstacle(self.modules[module], Stand(at)),
                                             self._parts_of(planner))
            lo, hi = found
            if any(lo <= b and hi >= a for a, b in stretches):
                return True
        return False

    def _stretch(self, module: str, points: Sequence[Point]) -> tuple[float, float]:
        """The stretch of the module's virtual x-axis its centre covers at these points."""
        v = self._view(module, {})
        xs = [v.centre(p)[0] for p in points]
        return min(xs), max(xs)

    def inside(self, module: str, at: Point) -> bool:
        return self.modules[module].fits(self.workspace, at)

    def plan(self, module: str, start: Point, goal: Point, placements: Placements,
             straight_line: bool = False) -> Plan:
        return self._plan(module, start, goal, placements, straight_line)[0]

    def _plan(self, module: str, start: Point, goal: Point, placements: Placements,
              straight_line: bool) -> tuple[Plan, list[tuple[float, float]]]:
        """plan(), with the stretches of the axis the answer looked at
        (planner.py looks at the goal, then the start, then between)."""
        found = plan(self._view(module, placements), start, goal, self.profile, straight_line=straight_line)
        st = found.status
        if st is PlanStatus.OUTSIDE:
            looked = []
        elif st is PlanStatus.OCCUPIED:
            looked = [self._stretch(module, [goal])]
        elif st is PlanStatus.START_BLOCKED:
            looked = [self._stretch(module, [goal]), self._stretch(module, [start])]
        else:
            looked = [self._stretch(module, [start, goal])]
        return found, looked

    def path_free(self, module: str, path: Sequence[Point], placements: Placements) -> bool:
        # A view of this world already built answers at once; otherwise the
        # obstacles are asked one by one, and no view is built for a world
        # (moves in progress, their paths shrinking) that will not recur.
        found = self._memo.get(_key(module, placements))
        if found is not None:
            return found.path_free(path)
        mods = self.modules
        return first_hit(self.workspace, mods[module], [Obstacle(mods[mid], pl) for mid, pl in placements.items()],
                         path, self._parts_of(module)) is None

    def obstruction(self, module: str, path: Sequence[Point], placements: Placements) -> tuple[bool, str | None]:
        """:meth:`path_free`, and one placed module the path would hit (the
        first in ``placements``' order; None: free, or a point of it is out of
        reach), in one pass over the obstacles: no view is built."""
        mods = self.modules
        obstacles = [Obstacle(mods[mid], pl) for mid, pl in placements.items()]
        k = first_hit(self.workspace, mods[module], obstacles, path, self._parts_of(module))
        return k is None, (obstacles[k].module.id if k is not None and k >= 0 else None)

    def hits(self, module: str, path: Sequence[Point], placements: Placements) -> tuple[str, ...]:
        return self._view(module, placements).hits(path)

    def route(self, module: str, start: Point, goal: Point, placements: Placements, fixed: Placements,
              straight_line: bool = False) -> tuple[Plan, tuple[str, ...]]:
        # Every path from start to goal sweeps both end shadows and, at every
        # x between, the module's own strip along its cable edge; the path
        # that retracts to that edge, crosses and extends sweeps exactly
        # that (§5: moving along the own cable stays inside the own shadow).
        # So it hits a subset of what any other path hits, and leaves the
        # most room to the modules it displaces.
        fv = self._view(module, fixed)
        found = lowest(fv, start, goal, self.profile, straight_line=straight_line)
        if not found.found:
            return found, ()
        fixed_ids = fixed.keys()
        return found, tuple(mid for mid in self._view(module, placements).hits(found.path) if mid not in fixed_ids)

    def clash(self, module: str, at: Point, other: str, other_at: Point) -> bool:
        return self._shadow(module, at).overlaps(self._shadow(other, other_at))

    def clashing(self, module: str, at: Point, others: Sequence[tuple[str, Point]]) -> list[int]:
        """:meth:`clash` against many at once: the indices of ``others``
        (module, place) that clash with the module at ``at``, without the
        policy's two calls per pair."""
        r, shadow = self._shadow(module, at), self._shadow
        return [k for k, (o, p) in enumerate(others) if r.overlaps(shadow(o, p))]

    def _shadow(self, module: str, at: Point) -> Rect:
        key = (module, at)
        found = self._shadows.get(key)
        if found is None:
            if len(self._shadows) >= 16 * _MEMO_SIZE:
                self._shadows.clear()
            found = self._shadows[key] = self.modules[module].shadow(self.workspace, at)
        return found

    def displacement(self, module: str, at: Point, placements: Placements,
                     clear: Sequence[tuple[str, Sweep]], fixed: Placements,
                     stretches: list[tuple[float, float]] | None = None) -> Point | None:
        """``stretches`` (optional, for :class:`Scope`): where the answer
        looked, appended (see :meth:`_looked`)."""
        # Reachable around the fixed modules: exactly when plan() would find a
        # path there (§5: the place is free, and the contour does not drop
        # below the lowest centre between here and there), asked of one
        # running minimum instead of one plan per candidate place.
        v = self._view(module, fixed)
        s = v.centre(at)
        if stretches is not None:
            stretches.append((s[0], s[0]))
        if not v.reachable(s) or s[1] > v.contour.value_at(s[0]) + LENGTH:
            return None
        low = v.contour.minimum_from(s[0])
        floor = v.ymin - LENGTH
        # No place past where the fixed contour first drops 2 LENGTH under
        # the lowest centre is eligible: only the candidates inside are costed.
        span = low.reach(floor - 2 * LENGTH)

        def reachable(place: Point) -> bool:
            m = low(v.centre(place)[0])
            return m >= floor or (m >= floor - 2 * LENGTH and self.plan(module, at, place, fixed).found)

        def disturbed(place: Point) -> int:
            """How many modules the way there displaces: the path the
            module's own node will take (route)."""
            return len(self.route(module, at, place, placements, fixed)[1])

        # Least disturbance first (spec: DisplacementDestination): of the
        # places clear of the fixed modules and of the tree's paths, the one
        # whose way there displaces the fewest modules, then the nearest. The
        # nearest place clear of everybody that the module reaches without
        # displacing anybody ends the scan (the others are displaced in turn,
        # §3.3.1 step 3). Candidates: beside the breakpoints of the whole
        # world's contour and of the fixed modules' (each merged with the
        # tree's paths), in the order of their cost.
        near = self._costed_places(module, at, placements, clear, span)
        seen = {p for _, p in near}
        pool = near + [cp for cp in self._costed_places(module, at, fixed, clear, span) if cp[1] not in seen]
        pool.sort(key=lambda cp: cp[0])
        best: tuple[int, float, Point] | None = None
        world, fixed_ids = self._view(module, placements), fixed.keys()

        def standing_there(place: Point) -> int:
            """How many of the displaceable stand where the place is: a lower
            bound of disturbed() (the way there ends there)."""
            return sum(1 for mid in world.hits([place]) if mid not in fixed_ids)

        for cost, place in pool:
            if best is not None and best[0] <= standing_there(place):
                continue   # it cannot do better than the best so far
            if not reachable(place):
                continue
            n = disturbed(place)
            if best is None or n < best[0]:
                best = (n, cost, place)
                if n == 0:
                    break
        if stretches is not None:
            stretches.extend(self._looked(module, v, s[0], clear, best[1] if best and best[0] == 0 else math.inf))
        return best[2] if best is not None else None

    def _looked(self, module: str, v: View, x: float, clear: Sequence[tuple[str, Sweep]],
                cost: float) -> list[tuple[float, float]]:
        """Where one pass of :meth:`displacement` over a world's candidate
        places looked, from the module's centre at ``x`` (virtual), when the
        place it took cost ``cost`` (inf: it took none).

        A candidate costs at least its distance at top speed, so none
        farther than ``vmax * cost`` came first. No candidate past the
        first place on either side where the fixed contour ``v`` drops more
        than 2 LENGTH under the lowest centre was eligible, whatever stands
        there. Inside, the candidates are the breakpoints of the world's
        contour merged with the swept paths to clear, and the merged
        contour's values are the world's notch values (a world of standing
        modules: no arithmetic) or the swept paths' pieces cut at the
        world's breakpoints, which for a sloped piece is arithmetic on where
        it was cut: so the stretch grows to cover every sloped piece it meets."""
        c = v.contour
        dip = v.ymin - 3 * LENGTH
        far = self.profile.max_velocity * cost * (1 + 1e-9) + 1.0 if cost < math.inf else math.inf
        lo, hi = max(c.lo, x - far), min(c.hi, x + far)
        xs, pv, yl = c.xs, c.pv, c.yl
        for j in range(len(xs)):                  # the first dip to the right of x
            if xs[j] >= x and (pv[j] < dip or (j < len(yl) and yl[j] < dip)):
                hi = min(hi, xs[j])
                break
        for j in range(len(xs) - 1, -1, -1):      # ... and to the left
            if xs[j] <= x and (pv[j] < dip or (j > 0 and yl[j - 1] < dip)):
                lo = max(lo, xs[j])
                break
        lo, hi = min(lo, x), max(hi, x)
        if clear:
            sw = self._view(module, {}, clear).contour
            sloped = [(sw.xs[i], sw.xs[i + 1]) for i in range(len(sw)) if sw.yl[i] != sw.yr[i]]
            grown = True
            while grown:
                grown = False
                for a, b in sloped:
                    if a <= hi and b >= lo and (a < lo or b > hi):
                        lo, hi, grown = min(lo, a), max(hi, b), True
        return [(lo, hi)]

    def _places(self, module: str, at: Point, placements: Placements,
                clear: Sequence[tuple[str, Sweep]]) -> list[Point]:
        """Candidate resting places that clear ``placements`` and ``clear``, nearest first."""
        return [p for _, p in self._costed_places(module, at, placements, clear)]

    def _costed_places(self, module: str, at: Point, placements: Placements,
                       clear: Sequence[tuple[str, Sweep]],
                       span: tuple[float, float] | None = None) -> list[tuple[float, Point]]:
        """:meth:`_places`, each with its cost (s: retracting, then across);
        with ``span`` (virtual x), only those within it (and the module's own
        place), in the same order.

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
        if span is not None:   # widened by _MARGIN: a place's centre is its x to within a rounding
            a, b = span[0] - _MARGIN, span[1] + _MARGIN
            xs = {bx for bx in xs if a <= bx <= b}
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
        return [(cost, p) for cost, _, p in candidates]


_MARGIN = 1e-3   # mm each noted stretch is widened by: a superset is always safe


@dataclass(slots=True)
class Scope:
    """What the answers to a run of questions (one search) depend on.

    In a world of standing modules (the STATIC perspective, and the worlds
    the displacement search derives from it) a planning module's contour
    is flat: its values are notch values and its breakpoints notch ends,
    with no arithmetic between obstacles. So every answer about a stretch
    of the planning module's virtual x-axis (a plan between two points, a
    path's hits, whether it is free) is a function of the obstacles whose
    notches meet that stretch, to the last bit: an obstacle anywhere else
    changes nothing in it (a displacement's stretch is found by
    :meth:`ContourGeometry._looked`). The modules whose own records the
    questions read are the planning modules. ``whole``: some answer
    depends on the whole world (a question about a world where some module
    sweeps a path)."""

    stretches: dict[str, list[tuple[float, float]]] = field(default_factory=dict)  # planning module -> stretches
    modules: set[str] = field(default_factory=set)        # the planning modules
    whole: bool = False

    def note(self, planner: str, placements: Placements, stretches: Sequence[tuple[float, float]]) -> None:
        self.modules.add(planner)
        if not self.whole and any(type(pl) is not Stand for pl in placements.values()):
            self.whole = True
        mine = self.stretches.setdefault(planner, [])
        mine.extend((a - _MARGIN, b + _MARGIN) for a, b in stretches)


class _Scoped:
    """A ContourGeometry that notes in a :class:`Scope` what each answer depends on."""

    __slots__ = ("geo", "scope")

    def __init__(self, geo: ContourGeometry, scope: Scope) -> None:
        self.geo, self.scope = geo, scope

    def inside(self, module: str, at: Point) -> bool:
        return self.geo.inside(module, at)

    def clash(self, module: str, at: Point, other: str, other_at: Point) -> bool:
        return self.geo.clash(module, at, other, other_at)

    def plan(self, module: str, start: Point, goal: Point, placements: Placements,
             straight_line: bool = False) -> Plan:
        found, looked = self.geo._plan(module, start, goal, placements, straight_line)
        self.scope.note(module, placements, looked)
        return found

    def path_free(self, module: str, path: Sequence[Point], placements: Placements) -> bool:
        self.scope.note(module, placements, [self.geo._stretch(module, path)])
        return self.geo.path_free(module, path, placements)

    def hits(self, module: str, path: Sequence[Point], placements: Placements) -> tuple[str, ...]:
        self.scope.note(module, placements, [self.geo._stretch(module, path)])
        return self.geo.hits(module, path, placements)

    def route(self, module: str, start: Point, goal: Point, placements: Placements, fixed: Placements,
              straight_line: bool = False) -> tuple[Plan, tuple[str, ...]]:
        # Both worlds are looked at between the start and the goal only (the
        # candidates are monotone in the virtual x; their heights are the
        # world's notch values there).
        self.scope.note(module, {**placements, **fixed}, [self.geo._stretch(module, [start, goal])])
        return self.geo.route(module, start, goal, placements, fixed, straight_line)

    def displacement(self, module: str, at: Point, placements: Placements,
                     clear: Sequence[tuple[str, Sweep]], fixed: Placements) -> Point | None:
        looked: list[tuple[float, float]] = []
        found = self.geo.displacement(module, at, placements, clear, fixed, looked)
        self.scope.note(module, {**placements, **fixed}, looked)
        return found


def _key(module: str, placements: Placements, extra: Sequence[tuple[str, Sweep]] = ()) -> tuple:
    """The view memo's key: the planning module and its world."""
    return (module, frozenset(placements.items()), tuple(extra))
