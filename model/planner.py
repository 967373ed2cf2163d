"""Paths of at most three segments under the obstacle contour (paper §5).

Theory of operation. In the planning module's virtual frame the free space
is the hypograph of the contour f, so moving *down* (retracting along the
own cable) from a free point never collides. Hence, unless some obstacle
splits the workspace (f drops below the lowest reachable centre between
start and goal), the path "retract to height y*, move across, extend" is
free for y* = min(y_start, y_goal, min f on [x_start, x_goal]): the highest
such height, so the shortest of that family. Cheaper candidates are tried
too: the straight line, and the two L-shaped paths (across then along the
cable, or along the cable then across). Every candidate is *reasonable*
(monotone in the virtual x, §4.2.3). They are ranked by the minimum time
the kinematic profile gives them, every via point a full stop — which
refines the paper's "fewer segments unless much longer".

Completeness: if any straight, L-shaped or retract-across-extend path is
free, a path is returned (the first two are tested exactly; any free
retract height is at most y*, and y* is then free too).

The result is a value: a :class:`Plan` with a path, or with no path and a
reason; expected outcomes never raise.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from tether.model.tolerance import LENGTH
from tether.model.cspace import View
from tether.model.kinematics import Profile, path_time
from tether.model.world import Point


class PlanStatus(str, Enum):
    FOUND = "found"
    OUTSIDE = "destination outside the workspace"
    OCCUPIED = "destination occupied"
    START_BLOCKED = "start position in collision"
    SPLIT = "workspace split"
    STRAIGHT_BLOCKED = "straight line blocked"


@dataclass(frozen=True, slots=True)
class Plan:
    """A path (world points of interest, start first) or the reason there is none."""

    status: PlanStatus
    path: tuple[Point, ...] | None = None
    time: float = 0.0                 # minimum time of the path under the profile
    blockers: tuple[str, ...] = ()    # obstacle modules responsible when there is no path
    shape: str = ""                   # "straight", "L", "retract" (or "none")

    @property
    def found(self) -> bool:
        return self.path is not None

    @property
    def reason(self) -> str | None:
        if self.path is not None:
            return None
        if self.blockers:
            return f"{self.status.value} by {', '.join(self.blockers)}"
        return self.status.value


def plan(view: View, start: Point, goal: Point, profile: Profile, *, straight_line: bool = False) -> Plan:
    """Plan the planning module's move from ``start`` to ``goal`` (world points of interest).

    The path found starts exactly at ``start`` and ends exactly at ``goal``;
    its via points take each coordinate from the start or the goal when they
    share it, and map back once the one they do not (a retraction height),
    so no float round trip through the virtual frame shows in the answer."""
    c = view.contour
    settled = _ends(view, start, goal)
    if settled is not None:
        return settled
    s, g = view.centre(start), view.centre(goal)
    if c.segment_free(s, g):
        return _found([start, goal], profile, "straight")
    if straight_line:
        return Plan(PlanStatus.STRAIGHT_BLOCKED, blockers=view.hits([start, goal]), shape="none")
    floor = c.minimum(s[0], g[0])
    if floor < view.ymin - LENGTH:
        return Plan(PlanStatus.SPLIT, blockers=view.splitters(s[0], g[0]), shape="none")
    candidates = []
    # The two L-shapes: across then along the cable, along the cable then across.
    for via, corner in (((g[0], s[1]), view.via(goal, start)), ((s[0], g[1]), view.via(start, goal))):
        if c.segment_free(s, via) and c.segment_free(via, g):
            candidates.append(([start, corner, goal], "L"))
    y = min(s[1], g[1], max(floor, view.ymin))
    if y < s[1] and y < g[1] and s[0] != g[0]:  # otherwise it is one of the L-shapes above
        candidates.append(([start, view.via(start, y), view.via(goal, y), goal], "retract"))
    if not candidates:  # cannot happen when the contour is consistent; say so plainly
        return Plan(PlanStatus.SPLIT, blockers=view.splitters(s[0], g[0]), shape="none")
    return min((_found(pts, profile, shape) for pts, shape in candidates), key=lambda p: p.time)


def lowest(view: View, start: Point, goal: Point, profile: Profile, *, straight_line: bool = False) -> Plan:
    """The path that sweeps the least (the displacement search's, §3.3.1
    step 3): retract to the cable edge, across, extend; a straight line
    when both ends share the virtual x (or one is asked for). Any path from
    start to goal sweeps both end shadows and, at every virtual x between,
    the module's strip along its cable edge (its shadow at the lowest
    centre); this one sweeps exactly that, so it is free when any path is,
    and hits a subset of what any other path hits. Refused, like
    :func:`plan`, when an end is not free, or it is not free in ``view``."""
    c = view.contour
    settled = _ends(view, start, goal)
    if settled is not None:
        return settled
    s, g = view.centre(start), view.centre(goal)
    if straight_line or s[0] == g[0]:
        if c.segment_free(s, g):
            return _found([start, goal], profile, "straight")
        return Plan(PlanStatus.STRAIGHT_BLOCKED, blockers=view.hits([start, goal]), shape="none")
    if c.minimum(s[0], g[0]) < view.ymin - LENGTH:
        return Plan(PlanStatus.SPLIT, blockers=view.splitters(s[0], g[0]), shape="none")
    y = view.ymin
    pts = [start]
    if s[1] > y:
        pts.append(view.via(start, y))
    if g[1] > y:
        pts.append(view.via(goal, y))
    pts.append(goal)
    return _found(pts, profile, "retract")


def _ends(view: View, start: Point, goal: Point) -> Plan | None:
    """What the ends alone decide: why no path can start at ``start`` and
    end at ``goal``, or the path of no length when they are one place
    (None: both are free and apart)."""
    c = view.contour
    s, g = view.centre(start), view.centre(goal)
    if not view.reachable(g):
        return Plan(PlanStatus.OUTSIDE, shape="none")
    if g[1] > c.value_at(_clamp(g[0], c)) + LENGTH:
        return Plan(PlanStatus.OCCUPIED, blockers=view.hits([goal]), shape="none")
    if not view.reachable(s) or s[1] > c.value_at(_clamp(s[0], c)) + LENGTH:
        return Plan(PlanStatus.START_BLOCKED, blockers=view.hits([start]), shape="none")
    if start == goal:
        return Plan(PlanStatus.FOUND, (start,), 0.0, shape="straight")
    return None


def _clamp(x: float, c) -> float:
    """A centre within LENGTH of the domain, onto it (the reachable box allows that much)."""
    return min(max(x, c.lo), c.hi)


def _found(path: list[Point], profile: Profile, shape: str) -> Plan:
    return Plan(PlanStatus.FOUND, tuple(path), path_time(profile, path), shape=shape)
