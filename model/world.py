"""The world of a workcell: workspace, modules, shadows (paper §4.1).

Units are millimetres and seconds; the workspace is ``[0, W] x [0, H]``, x east,
y north. A module is *at* p when its point of interest is at p; its footprint
centre is ``p - tool``. Its *shadow* is the footprint, grown by the
workspace's clearance on every side, extended along the two sides that face
the cable edge up to that edge, clipped to the workspace: the cable is a rigid part of the
module (§4.1), so shadows are what collide. Two shadows collide when their
intersection has positive area, more than the one tolerance deep in both
directions (tolerance.py); touching is allowed.

Everything here is a frozen value. Building these values from JSON, with
checking, is :mod:`tether.model.scenario`'s job.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import TYPE_CHECKING

from tether.model.tolerance import LENGTH

if TYPE_CHECKING:
    from tether.model.kinematics import Profile

Point = tuple[float, float]


class Edge(str, Enum):
    """A workspace edge; a module's cable runs to one of them."""

    SOUTH = "south"
    NORTH = "north"
    EAST = "east"
    WEST = "west"


@dataclass(frozen=True, slots=True)
class Rect:
    """A closed axis-aligned rectangle ``[x0, x1] x [y0, y1]``."""

    x0: float
    y0: float
    x1: float
    y1: float

    def overlaps(self, other: Rect) -> bool:
        """True when the two overlap by more than LENGTH in both directions:
        touching, within the one tolerance, is not overlap (tolerance.py)."""
        return (min(self.x1, other.x1) - max(self.x0, other.x0) > LENGTH
                and min(self.y1, other.y1) - max(self.y0, other.y0) > LENGTH)

    @property
    def width(self) -> float:
        return self.x1 - self.x0

    @property
    def height(self) -> float:
        return self.y1 - self.y0


@dataclass(frozen=True, slots=True)
class Workspace:
    """The platen: ``[0, width] x [0, height]``; ``clearance`` grows every footprint."""

    width: float
    height: float
    clearance: float = 0.0

    @property
    def rect(self) -> Rect:
        return Rect(0.0, 0.0, self.width, self.height)


@dataclass(frozen=True, slots=True)
class Module:
    """A robot module as the scenario describes it.

    ``path`` is the rest of the path of a module that is moving, starting at
    ``at``; ``None`` for a module standing still.
    """

    id: str
    size: tuple[float, float]
    cable: Edge
    at: Point
    tool: Point = (0.0, 0.0)
    path: tuple[Point, ...] | None = None

    def centre(self, at: Point | None = None) -> Point:
        """Footprint centre when the point of interest is at ``at`` (default: now)."""
        px, py = self.at if at is None else at
        return (px - self.tool[0], py - self.tool[1])

    def footprint(self, at: Point | None = None, grow: float = 0.0) -> Rect:
        """The footprint rectangle at ``at``, grown by ``grow`` on every side."""
        cx, cy = self.centre(at)
        hw = self.size[0] / 2.0 + grow
        hh = self.size[1] / 2.0 + grow
        return Rect(cx - hw, cy - hh, cx + hw, cy + hh)

    def shadow(self, workspace: Workspace, at: Point | None = None) -> Rect:
        """Footprint with clearance plus the cable strip to the cable edge."""
        return shadow_of(self.footprint(at, workspace.clearance), self.cable, workspace)

    def fits(self, workspace: Workspace, at: Point | None = None) -> bool:
        """True when the (ungrown) footprint at ``at`` lies inside the
        workspace, poking out by LENGTH at most (tolerance.py)."""
        cx, cy = self.centre(at)
        hw, hh = self.size[0] / 2.0 - LENGTH, self.size[1] / 2.0 - LENGTH
        return hw <= cx <= workspace.width - hw and hh <= cy <= workspace.height - hh


def shadow_of(footprint: Rect, cable: Edge, workspace: Workspace) -> Rect:
    """Extend ``footprint`` along the sides facing ``cable`` to that edge.

    The result is clipped to the workspace: clearance that pokes past an edge
    of the platen covers nothing another module could occupy.
    """
    f = footprint
    x0, y0 = max(f.x0, 0.0), max(f.y0, 0.0)
    x1, y1 = min(f.x1, workspace.width), min(f.y1, workspace.height)
    if cable is Edge.SOUTH:
        return Rect(x0, 0.0, x1, y1)
    if cable is Edge.NORTH:
        return Rect(x0, y0, x1, workspace.height)
    if cable is Edge.WEST:
        return Rect(0.0, y0, x1, y1)
    return Rect(x0, y0, workspace.width, y1)


@dataclass(frozen=True, slots=True)
class Request:
    """A move request as a process issued it: a destination and attributes.

    Attributes are kept as given; whether they make a legal request is the
    scheduler's decision (an illegal request is rejected with a reason, it is
    not a malformed document).
    """

    process: str
    module: str
    to: Point
    attributes: tuple[str, ...] = ()
    id: str | None = None             # the client's name for it; the scheduler's r<n> when absent


@dataclass(frozen=True, slots=True)
class Scenario:
    """A whole scenario: the world at time 0 and the requests to submit."""

    workspace: Workspace
    modules: tuple[Module, ...]
    profile: Profile
    requests: tuple[Request, ...] = ()
    _index: dict[str, Module] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_index", {m.id: m for m in self.modules})

    def module(self, module_id: str) -> Module | None:
        return self._index.get(module_id)

    @property
    def module_ids(self) -> tuple[str, ...]:
        return tuple(m.id for m in self.modules)
