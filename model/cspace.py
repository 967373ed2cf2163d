"""The world as one planning module sees it: obstacles in its virtual frame (§4.1-4.2).

A :class:`View` is built for one planning module from the other modules and
where each of them is taken to be: standing at a point (:class:`Stand`:
its current position, or its destination) or sweeping a path
(:class:`Sweep`: the rest of its path). The scheduler maps its perspectives
STATIC / IN_PROGRESS / COMMITTED onto these placements (§3.2); the view
neither knows nor cares which perspective it is.

Coordinates at this interface are world coordinates of the point of
interest, as everywhere else in tether. Inside, everything is the footprint
centre in the planning module's virtual frame, where the free space is the
hypograph of the obstacle contour.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import NamedTuple
from dataclasses import dataclass

from tether.model.contour import (Contour, Piece, envelope, flat_envelope, from_pieces,
                                  merge, notch, sweep_pieces)
from tether.model.frames import Frame
from tether.model.tolerance import LENGTH
from tether.model.world import Edge, Module, Point, Workspace

Box = tuple[float, float, float, float]


class Stand(NamedTuple):
    """The obstacle stands with its point of interest at ``at``.

    Placements are named tuples, not dataclasses: the scheduler makes one
    per module per world, and the geometry's memos hash whole worlds of
    them (a tuple hashes in C). Tell them apart by type, never by equality
    with a bare tuple."""

    at: Point


class Sweep(NamedTuple):
    """The obstacle sweeps ``path`` (its current position first)."""

    path: tuple[Point, ...]


Placement = Stand | Sweep


class Obstacle(NamedTuple):
    """A module where the planning module's world has it. A named tuple, not
    a dataclass: views and start checks make one per module per question,
    and a frozen dataclass costs a microsecond to make."""

    module: Module
    placement: Placement


@dataclass(frozen=True, slots=True)
class View:
    """The planning module's C-space: reachable box, contour, and each obstacle's part."""

    workspace: Workspace
    module: Module
    frame: Frame
    hw: float        # half extents used for collisions (clearance included)
    hh: float
    xmin: float      # reachable centre box in the virtual frame (footprint inside)
    xmax: float
    ymin: float
    ymax: float
    contour: Contour
    parts: tuple[tuple[str, tuple[tuple[Piece, ...], ...]], ...]  # per obstacle: pieces per sweep segment
    spans: tuple[tuple[float, float], ...] = ()   # per obstacle (as parts): the stretch of x its pieces cover

    # --- coordinates --------------------------------------------------------

    def centre(self, p: Point) -> Point:
        """World point of interest -> virtual footprint centre."""
        m = self.module
        return self.frame.to_virtual((p[0] - m.tool[0], p[1] - m.tool[1]))

    def point_of_interest(self, c: Point) -> Point:
        """Virtual footprint centre -> world point of interest."""
        x, y = self.frame.to_world(c)
        return (x + self.module.tool[0], y + self.module.tool[1])

    def via(self, u: float | Point, v: float | Point) -> Point:
        """The world point of interest whose virtual centre is (u, v).

        Either coordinate may be given as a world point of interest that has
        it (a path's start or goal): that point's world coordinate is then
        copied, not mapped there and back, so a path's ends are exactly the
        start and the goal and its segments exactly axis-parallel where they
        should be. A number is a virtual coordinate, mapped back once."""
        fr, tool = self.frame, self.module.tool
        out = [0.0, 0.0]
        for k, given in ((0, u), (1, v)):
            axis = fr.world_axis(k)
            out[axis] = (given[axis] if isinstance(given, tuple)
                         else fr.coordinate_to_world(k, given) + tool[axis])
        return (out[0], out[1])

    def reachable(self, c: Point) -> bool:
        """The footprint at virtual centre c lies inside the workspace."""
        return _inside(c, self.xmin, self.xmax, self.ymin, self.ymax)

    # --- queries in world coordinates ---------------------------------------

    def point_free(self, p: Point) -> bool:
        c = self.centre(p)
        return self.reachable(c) and c[1] <= self.contour.value_at(_clamp(c[0], self)) + LENGTH

    def path_free(self, points: Sequence[Point]) -> bool:
        cs = [self.centre(p) for p in points]
        return all(self.reachable(c) for c in cs) and self.contour.path_free(cs)

    def hits(self, points: Sequence[Point]) -> tuple[str, ...]:
        """The obstacle modules the path would hit (each tested on its own).

        An obstacle's function is the minimum of its pieces (the ceiling
        elsewhere), so the path is above it somewhere iff it is above one of
        its pieces somewhere: each piece is tested alone, at the ends of the
        interval it shares with each segment (both are linear there).
        """
        cs = [self.centre(p) for p in points]
        segments = _segments(cs)
        # An obstacle whose pieces all lie outside the path's stretch of x is
        # hit by no segment (a piece is open: hit only inside both stretches).
        xl, xr = min(c[0] for c in cs), max(c[0] for c in cs)
        return tuple(mid for (mid, runs), (lo, hi) in zip(self.parts, self.spans)
                     if lo < xr and hi > xl and _hit(segments, runs))

    def splitters(self, x0: float, x1: float) -> tuple[str, ...]:
        """Obstacles whose contour dips below the lowest reachable centre between x0 and x1 (virtual).

        Each obstacle alone: one of its pieces goes below ``ymin`` where it
        overlaps [x0, x1] (its limits at the ends of the overlap bound it,
        the piece being linear).
        """
        lo, hi = min(x0, x1), max(x0, x1)
        floor = self.ymin - LENGTH
        out = []
        for mid, parts in self.parts:
            for run in parts:
                if any(_dips(piece, lo, hi, floor) for piece in run):
                    out.append(mid)
                    break
        return tuple(out)


def _dips(piece: Piece, lo: float, hi: float, floor: float) -> bool:
    a, b, y0, y1 = piece
    u, v = max(a, lo), min(b, hi)
    if u > v or (u == v and not a < u < b):
        return False
    at = lambda x: y0 + (y1 - y0) * (x - a) / (b - a)
    return min(at(u), at(v)) < floor


def _above_run(seg: tuple[Point, Point], run: tuple[Piece, ...]) -> bool:
    """The centre moving along seg rises above one obstacle run somewhere.

    A run is contiguous pieces, open at its two ends and continuous at its
    joints (a joint is inside the forbidden region, unlike the run's ends).
    """
    (px, py), (qx, qy) = seg
    if px == qx:  # a vertical segment: compare with the run's value at px
        if not run[0][0] < px < run[-1][1]:
            return False
        for a, b, y0, y1 in run:
            if a <= px <= b:
                return max(py, qy) > y0 + (y1 - y0) * (px - a) / (b - a) + LENGTH
        return False
    return any(_above(seg, piece) for piece in run)


def _above(seg: tuple[Point, Point], piece: Piece) -> bool:
    """The centre moving along a non-vertical seg rises above the piece (open interval) somewhere."""
    (px, py), (qx, qy) = seg
    a, b, y0, y1 = piece
    if px > qx:
        px, py, qx, qy = qx, qy, px, py
    u, v = max(a, px), min(b, qx)
    if u >= v:
        return False
    slope = (qy - py) / (qx - px)
    for x in (u, v):
        if py + slope * (x - px) > y0 + (y1 - y0) * (x - a) / (b - a) + LENGTH:
            return True
    return False


def _clamp(x: float, view: View) -> float:
    return min(max(x, view.contour.lo), view.contour.hi)


def virtual_box(frame: Frame, workspace: Workspace, module: Module, at: Point) -> Box:
    """The obstacle's shadow at ``at`` in ``frame``, as (a, b, c, d).

    Built unclipped (footprint grown by the clearance, the cable side pushed
    to its edge) so that it moves linearly with the module; clipping to the
    workspace would change nothing any module inside could touch. Written
    out (no Rect, no Frame methods) because view() calls it once per
    obstacle and via point.
    """
    cl = workspace.clearance
    sx, sy = (module.size[1], module.size[0]) if frame.b != 0 else module.size
    ox, oy = sx / 2.0 + cl, sy / 2.0 + cl
    x, y = at[0] - module.tool[0], at[1] - module.tool[1]
    u = frame.a * x + frame.b * y + frame.tu
    v = frame.c * x + frame.d * y + frame.tv
    edge = frame.edge_to_virtual(module.cable)
    return (min(u - ox, 0.0) if edge is Edge.WEST else u - ox,
            max(u + ox, frame.width) if edge is Edge.EAST else u + ox,
            min(v - oy, 0.0) if edge is Edge.SOUTH else v - oy,
            max(v + oy, frame.height) if edge is Edge.NORTH else v + oy)


def view(workspace: Workspace, module: Module, obstacles: Iterable[Obstacle],
         memo: dict | None = None) -> View:
    """Build the planning module's view of the world; O(n log n) in the obstacles.

    ``memo`` (optional, the caller's, one per planning module): each
    obstacle's contribution by (obstacle, placement), which depends on
    nothing else, so views of worlds that differ in a few modules share
    the work for the rest."""
    frame, hw, hh, xmin, xmax, ymin, ymax = _setting(workspace, module)
    notches: list[tuple[float, float, float, str]] = []
    sloped: list[Contour] = []
    parts: list[tuple[str, tuple[tuple[Piece, ...], ...]]] = []
    spans: list[tuple[float, float]] = []
    for ob in obstacles:
        if ob.module.id == module.id:
            continue
        got = _part(frame, workspace, ob, hw, hh, ymax, memo)
        notches.extend(got[0])
        sloped.extend(got[1])
        parts.append(got[2])
        spans.append(got[3])
    contour = flat_envelope(0.0, frame.width, ymax, notches)
    if sloped:
        contour = merge(contour, envelope(sloped))
    return View(workspace, module, frame, hw, hh, xmin, xmax, ymin, ymax, contour, tuple(parts), tuple(spans))


def path_clear(workspace: Workspace, module: Module, obstacles: Iterable[Obstacle], points: Sequence[Point],
               memo: dict | None = None) -> bool:
    """``view(workspace, module, obstacles, memo).path_free(points)``, without
    building the contour: the path is free iff every point is reachable and
    no obstacle is hit, each tested on its own (as :meth:`View.hits` does;
    a test checks the two agree). O(n) in the obstacles, and it stops at the
    first one hit: the question a move's start asks at every control cycle,
    of a world that changes as modules move."""
    return first_hit(workspace, module, obstacles, points, memo) is None


def first_hit(workspace: Workspace, module: Module, obstacles: Sequence[Obstacle], points: Sequence[Point],
              memo: dict | None = None) -> int | None:
    """Why :func:`path_clear` says no: the index of the first obstacle hit
    (-1: a point of the path is out of reach), or None when the path is clear."""
    frame, hw, hh, xmin, xmax, ymin, ymax = _setting(workspace, module)
    tx, ty = module.tool
    cs = [frame.to_virtual((p[0] - tx, p[1] - ty)) for p in points]
    if not all(_inside(c, xmin, xmax, ymin, ymax) for c in cs):
        return -1
    segments = _segments(cs)
    # An obstacle whose pieces all lie outside the path's stretch of x is hit
    # by no segment (a piece is open: it is hit only inside both stretches).
    xl, xr = min(c[0] for c in cs), max(c[0] for c in cs)
    for k, ob in enumerate(obstacles):
        if ob.module.id == module.id:
            continue
        got = _part(frame, workspace, ob, hw, hh, ymax, memo)
        lo, hi = got[3]
        if lo >= xr or hi <= xl:
            continue
        if _hit(segments, got[2][1]):
            return k
    return None


def reach(v: View, ob: Obstacle, memo: dict | None = None) -> tuple[float, float]:
    """The stretch of ``v``'s virtual x-axis that the obstacle's part of the
    view covers (the closure of its pieces); elsewhere the obstacle is the
    ceiling, so it can take part in no answer about another stretch.
    ``memo``: view()'s, for the same planning module."""
    return _part(v.frame, v.workspace, ob, v.hw, v.hh, v.ymax, memo)[3]


def _inside(c: Point, xmin: float, xmax: float, ymin: float, ymax: float) -> bool:
    return (xmin - LENGTH <= c[0] <= xmax + LENGTH) and (ymin - LENGTH <= c[1] <= ymax + LENGTH)


def _segments(cs: Sequence[Point]) -> list[tuple[Point, Point]]:
    """A path's segments (a path of one point: a segment of no length)."""
    return list(zip(cs, cs[1:])) if len(cs) > 1 else [(cs[0], cs[0])]


def _hit(segments: Sequence[tuple[Point, Point]], runs: tuple[tuple[Piece, ...], ...]) -> bool:
    """One obstacle's runs are hit by some segment."""
    return any(_above_run(seg, run) for seg in segments for run in runs)


def _setting(workspace: Workspace, module: Module) -> tuple[Frame, float, float, float, float, float, float]:
    """The planning module's frame, collision half extents (clearance
    included) and reachable centre box."""
    frame = Frame.of(module.cable, workspace)
    w, h = frame.size_to_virtual(module.size)
    cl = workspace.clearance
    return (frame, w / 2.0 + cl, h / 2.0 + cl, w / 2.0, frame.width - w / 2.0, h / 2.0, frame.height - h / 2.0)


def _part(frame: Frame, workspace: Workspace, ob: Obstacle, hw: float, hh: float, ymax: float,
          memo: dict | None) -> tuple[tuple, tuple, tuple, tuple[float, float]]:
    """One obstacle's contribution, from the memo when it is there."""
    key = (ob.module.id, ob.placement)
    got = memo.get(key) if memo is not None else None
    if got is None:
        got = _contribution(frame, workspace, ob.module, ob.placement, hw, hh, ymax)
        if memo is not None:
            memo[key] = got
    return got


def _contribution(frame: Frame, workspace: Workspace, m: Module, pl: Placement, hw: float, hh: float,
                  ymax: float) -> tuple[tuple, tuple, tuple, tuple[float, float]]:
    """One obstacle's part of a view: its flat notches, its sloped contours,
    its pieces per segment (for hits), and the stretch of x they cover (the
    closure of its pieces; elsewhere it is the ceiling)."""
    lo, hi = 0.0, frame.width
    # Touching within the one tolerance is no collision (tolerance.py): along
    # x the obstacle is narrowed by LENGTH on each side here; along y the
    # queries allow LENGTH above the contour.
    hw = hw - LENGTH
    if type(pl) is Stand:
        left, right, val = notch(virtual_box(frame, workspace, m, pl.at), hw, hh)
        return ((left, right, val, m.id),), (), (m.id, (((left, right, val, val),),)), (left, right)
    notches, sloped, segments = [], [], []
    boxes = [virtual_box(frame, workspace, m, p) for p in pl.path]
    for b0, b1 in zip(boxes, boxes[1:]):
        pieces = sweep_pieces(b0, b1, hw, hh)
        segments.append(tuple(pieces))
        if len(pieces) == 1:
            a, b, v, _ = pieces[0]
            notches.append((a, b, v, m.id))
        else:
            sloped.append(from_pieces(lo, hi, ymax, pieces, m.id))
    if len(boxes) == 1:  # a "path" of one point: standing there
        a, b, v = notch(boxes[0], hw, hh)
        notches.append((a, b, v, m.id))
        segments.append(((a, b, v, v),))
    span = (min(run[0][0] for run in segments), max(run[-1][1] for run in segments))
    return tuple(notches), tuple(sloped), (m.id, tuple(segments)), span
