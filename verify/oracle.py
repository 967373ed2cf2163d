"""An exhaustive displacement oracle for small worlds (issue 15), sharing no code with the model.

What it answers. Given a scenario as a plain dict (docs/design.md §8) and
one request (module R, destination g), is there a sequence of at most
three moves that serves the request, where

* moves are sequential: one module moves, every other one stands still
  (a *busy* module, one with a ``path``, sweeps the whole of the rest of its
  path for the whole time and is never displaced);
* R moves last, once; every other move displaces a *displaceable* module
  (no ``path``, and not owned by a process other than the request's; a
  module's ``"owner"`` is this oracle's own extension of the format, since
  a §8 scenario has no owner field), each at most once;
* every move follows a *reasonable* path of at most three segments in the
  mover's virtual frame (cable edge at the bottom): the straight line, the
  two L paths, or retract-across-extend at a level r at or below both
  ends; and it is valid when the region its shadow sweeps has no overlap of
  area > :data:`AREA` (1e-6 mm²) with any other module's shadow (or busy
  sweep) at that moment, and its footprint stays inside the workspace.
  An axis-aligned segment sweeps the bounding box of its end shadows; a
  diagonal one the convex hull of its two *unclipped* shadows, clipped to
  the workspace (the hull of clipped shadows misses corners, see
  tests/geometry_oracle.py).

Two lemmas make "exhaustive" cheap, and exact where they apply.

1. *The lowest retraction dominates.* Let P* be the path that retracts to
   the lowest level the footprint allows (centre h/2 above the cable edge),
   crosses, and extends. Its region is shadow(start) ∪ strip ∪ shadow(goal),
   where the strip is the shadow translated along the cable edge at the
   lowest level. Every other path of the family sweeps a superset: the
   straight line's hull contains both end shadows and, since both unclipped
   shadows reach down to the edge, the box below the lower of their tops,
   which contains the strip; an L path or a higher retraction crosses at a
   higher level (a taller strip) or passes the shadow of a higher corner.
   Overlap with a fixed set only grows with the region, so *a module has a
   valid move in the family iff P* is valid*. The levels r therefore need
   no discretization; :func:`candidate_paths` still lists the family
   (straight, both Ls, r at the ends' own level and every :data:`LEVEL_STEP`
   mm down to the lowest) to choose the path reported and for the tests.
2. *Displaced modules park fully retracted.* For a place at a given
   position u along the cable edge, moving it down to the lowest level
   shrinks both its final shadow and its move's region (lemma 1), and every
   constraint on a displaced module is "avoid something". So only places on
   the lowest row are searched: u on a :data:`GRID` mm grid over the whole
   reachable range, plus the module's own u, plus every *contact* position
   (its grown footprint touching an edge of some shadow, busy sweep's
   bounding box or the requester's region along the cable axis) for the
   world of that moment, so places in tight gaps are found.

Search. R's final move is valid iff P*(R) misses every other module's final
shadow. So H, the modules whose shadows P*(R) hits now, must all be
displaced, and every displaced module must end clear of P*(R). |H| = 0:
"static". Any module of H not displaceable, or |H| > 2: None. |H| = 1
(module A): "one" if A has a valid move in the original world to a place
clear of P*(R); else "cascade" if some helper C (a displaceable module that
A's moves need out of the way) moves first to a place clear of P*(R), after
which A can. |H| = 2 (A, B): "two" if there are places for both with each
move valid in the original world and in the world after the other's move
(either order works); else "cascade" if one order works (the second can move
only after the first has). The minimal number of moves is so also the class.
(On the generator's worlds "either order works" has never been the deciding
condition: every pair of blockers that could each move in the original
world had compatible places. It is checked all the same.)

What this oracle does not model, so "solved by the oracle" is a lower
bound on "solvable", and "unsolved" means unsolved *within this model*:

* concurrent motion (two modules moving at once, a "train" on one edge);
* more than three moves, a module moving twice, or more than one helper;
* paths outside the family: more than three segments, diagonal legs in a
  polyline, paths that are not monotone along the cable edge;
* places of displaced modules only on the 5 mm grid and first-order
  contacts: a place that works only within an interval narrower than the
  grid whose ends are defined by a *second* displaced module's final place
  (two modules squeezed into one gap, the first placed against where the
  second will stand) can be missed;
* a busy module's diagonal sweep contributes contacts from its bounding box
  only (the grid covers the rest);
* the scenario's other requests (queues, ownership requests in flight) are
  ignored: only the world as it stands and the one request.

Collision is area > 1e-6 mm², stricter than tether's rule (overlap deeper
than 1e-6 mm in both axes) only at a hair's breadth from touching.
"""

from __future__ import annotations

from dataclasses import dataclass

import shapely

AREA = 1e-6          # mm²: an overlap of more area than this is a collision
LEN = 1e-6           # mm: places and coordinates this close are the same
GRID = 5.0           # mm between the searched places along a cable edge
LEVEL_STEP = 10.0    # mm between the retraction levels listed by candidate_paths

Point = tuple[float, float]
Box = tuple[float, float, float, float]   # x0, y0, x1, y1


# --- the world ---------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class Mod:
    id: str
    w: float
    h: float
    cable: str
    tool: Point
    at: Point
    path: tuple[Point, ...] | None = None   # busy: the rest of its path
    owner: str | None = None


@dataclass(frozen=True, slots=True)
class World:
    width: float
    height: float
    clearance: float
    mods: tuple[Mod, ...]

    def mod(self, mid: str) -> Mod:
        for m in self.mods:
            if m.id == mid:
                return m
        raise KeyError(mid)


def read_world(doc: dict) -> World:
    """A §8 scenario dict -> World; ValueError for a world this oracle cannot judge."""
    ws = doc["workspace"]
    mods = []
    for d in doc["modules"]:
        if d["cable"] not in ("south", "north", "east", "west"):
            raise ValueError(f"module {d['id']}: unknown cable edge {d['cable']!r}")
        path = tuple(tuple(map(float, p)) for p in d["path"]) if d.get("path") else None
        at = tuple(map(float, d["at"]))
        mods.append(Mod(str(d["id"]), float(d["size"][0]), float(d["size"][1]), d["cable"],
                        tuple(map(float, d.get("tool", (0.0, 0.0)))), at, path, d.get("owner")))
    world = World(float(ws["width"]), float(ws["height"]), float(ws.get("clearance", 0.0)), tuple(mods))
    for i, m in enumerate(world.mods):
        if not fits(world, m, m.at):
            raise ValueError(f"module {m.id} does not fit in the workspace at {m.at}")
        for o in world.mods[i + 1:]:
            if m.path is None and o.path is None and boxes_collide(shadow(world, m, m.at), shadow(world, o, o.at)):
                raise ValueError(f"the shadows of {m.id} and {o.id} overlap at the start")
    return world


# --- shadows and swept regions -------------------------------------------------

def footprint(world: World, m: Mod, p: Point, grow: float = 0.0) -> Box:
    cx, cy = p[0] - m.tool[0], p[1] - m.tool[1]
    hw, hh = m.w / 2.0 + grow, m.h / 2.0 + grow
    return (cx - hw, cy - hh, cx + hw, cy + hh)


def unclipped(world: World, m: Mod, p: Point) -> Box:
    x0, y0, x1, y1 = footprint(world, m, p, world.clearance)
    if m.cable == "south":
        y0 = min(y0, 0.0)
    elif m.cable == "north":
        y1 = max(y1, world.height)
    elif m.cable == "west":
        x0 = min(x0, 0.0)
    else:
        x1 = max(x1, world.width)
    return (x0, y0, x1, y1)


def clip(world: World, b: Box) -> Box:
    return (max(b[0], 0.0), max(b[1], 0.0), min(b[2], world.width), min(b[3], world.height))


def shadow(world: World, m: Mod, p: Point) -> Box:
    return clip(world, unclipped(world, m, p))


def fits(world: World, m: Mod, p: Point) -> bool:
    x0, y0, x1, y1 = footprint(world, m, p)
    return x0 >= -LEN and y0 >= -LEN and x1 <= world.width + LEN and y1 <= world.height + LEN


def segment_piece(world: World, m: Mod, p: Point, q: Point):
    """What the shadow sweeps from p to q: a Box when axis-aligned, else a shapely polygon."""
    if abs(p[0] - q[0]) <= LEN or abs(p[1] - q[1]) <= LEN:
        a, b = shadow(world, m, p), shadow(world, m, q)
        return (min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]))
    hull = shapely.union(shapely.box(*unclipped(world, m, p)), shapely.box(*unclipped(world, m, q))).convex_hull
    return hull.intersection(shapely.box(0.0, 0.0, world.width, world.height))


def path_pieces(world: World, m: Mod, path) -> list:
    if len(path) == 1:
        return [shadow(world, m, path[0])]
    return [segment_piece(world, m, p, q) for p, q in zip(path, path[1:])]


def boxes_collide(a: Box, b: Box) -> bool:
    dx = min(a[2], b[2]) - max(a[0], b[0])
    if dx <= 0.0:
        return False
    dy = min(a[3], b[3]) - max(a[1], b[1])
    return dy > 0.0 and dx * dy > AREA


def bounds(piece) -> Box:
    return piece if isinstance(piece, tuple) else tuple(piece.bounds)


def collide(a, b) -> bool:
    if isinstance(a, tuple) and isinstance(b, tuple):
        return boxes_collide(a, b)
    if not boxes_collide(bounds(a), bounds(b)):
        return False
    ga = shapely.box(*a) if isinstance(a, tuple) else a
    gb = shapely.box(*b) if isinstance(b, tuple) else b
    return ga.intersection(gb).area > AREA


def clear(pieces, obstacles) -> bool:
    return not any(collide(p, o) for p in pieces for o in obstacles)


# --- a module's frame, in world coordinates -----------------------------------

def along(m: Mod) -> int:
    """The world axis (0: x, 1: y) along the module's cable edge."""
    return 0 if m.cable in ("south", "north") else 1


def lowest(world: World, m: Mod) -> float:
    """The normal coordinate of 'at' with the module fully retracted onto its cable edge."""
    return {"south": m.h / 2.0 + m.tool[1], "north": world.height - m.h / 2.0 + m.tool[1],
            "west": m.w / 2.0 + m.tool[0], "east": world.width - m.w / 2.0 + m.tool[0]}[m.cable]


def along_range(world: World, m: Mod) -> tuple[float, float]:
    if along(m) == 0:
        return (m.w / 2.0 + m.tool[0], world.width - m.w / 2.0 + m.tool[0])
    return (m.h / 2.0 + m.tool[1], world.height - m.h / 2.0 + m.tool[1])


def point(m: Mod, u: float, v: float) -> Point:
    """The point with coordinate u along the cable edge and v across it."""
    return (u, v) if along(m) == 0 else (v, u)


def coords(m: Mod, p: Point) -> tuple[float, float]:
    """(along, normal) coordinates of p."""
    return (p[0], p[1]) if along(m) == 0 else (p[1], p[0])


def nearer_edge(m: Mod, a: float, b: float) -> float:
    """Of two normal coordinates, the one nearer the module's cable edge."""
    return min(a, b) if m.cable in ("south", "west") else max(a, b)


def _clean(path: list[Point]) -> tuple[Point, ...]:
    out = [path[0]]
    for p in path[1:]:
        if abs(p[0] - out[-1][0]) > LEN or abs(p[1] - out[-1][1]) > LEN:
            out.append(p)
    out[-1] = path[-1]
    return tuple(out)


def lowest_path(world: World, m: Mod, s: Point, g: Point) -> tuple[Point, ...]:
    """P*: retract fully, cross on the cable edge's row, extend (lemma 1's dominant path)."""
    (su, _), (gu, _) = coords(m, s), coords(m, g)
    v = lowest(world, m)
    return _clean([s, point(m, su, v), point(m, gu, v), g])


def candidate_paths(world: World, m: Mod, s: Point, g: Point) -> list[tuple[Point, ...]]:
    """The family, in the order a path is preferred: straight, the two Ls
    (across first, then along the cable first), retractions from the ends'
    own level down to the lowest every LEVEL_STEP mm."""
    (su, sv), (gu, gv) = coords(m, s), coords(m, g)
    low = lowest(world, m)
    out = [_clean([s, g]), _clean([s, point(m, gu, sv), g]), _clean([s, point(m, su, gv), g])]
    top = nearer_edge(m, sv, gv)
    sign = 1.0 if m.cable in ("south", "west") else -1.0   # direction away from the cable edge
    levels = [top]
    r = top - sign * LEVEL_STEP
    while sign * (r - low) > 0:
        levels.append(r)
        r -= sign * LEVEL_STEP
    levels.append(low)
    for r in levels:
        out.append(_clean([s, point(m, su, r), point(m, gu, r), g]))
    seen, unique = [], []
    for p in out:
        if p not in seen:
            seen.append(p)
            unique.append(p)
    return unique


# --- the search ----------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class Answer:
    kind: str | None                               # "static", "one", "two", "cascade", or None
    moves: tuple[tuple[str, tuple[Point, ...]], ...] | None   # (module, path) in order, R's last
    blockers: tuple[str, ...] = ()                 # H: the modules P*(R) hits in the world as it is
    reason: str = ""
    detail: str = ""                               # for a cascade: "helper" (C not in R's way) or "ordered"

    @property
    def solved(self) -> bool:
        return self.kind is not None

    @property
    def displacements(self) -> int:
        return len(self.moves) - 1 if self.moves else 0


class _Search:
    def __init__(self, world: World, rid: str, goal: Point, process: str | None) -> None:
        self.world, self.goal, self.process = world, goal, process
        self.R = world.mod(rid)
        self.busy = {m.id: path_pieces(world, m, m.path) for m in world.mods if m.path is not None}
        self.start = {m.id: m.at for m in world.mods if m.path is None}

    def displaceable(self, m: Mod) -> bool:
        return m.path is None and m.id != self.R.id and (m.owner is None or m.owner == self.process)

    def obstacles(self, mid: str, pos: dict[str, Point], without: str | None = None) -> list:
        """Every other module's shadow (or busy sweep) with the resting ones at
        pos; module ``without`` taken out of the world."""
        out = []
        for m in self.world.mods:
            if m.id in (mid, without):
                continue
            out.extend(self.busy[m.id] if m.path is not None else [shadow(self.world, m, pos[m.id])])
        return out

    def candidates(self, m: Mod, obstacles: list, avoid: list) -> list[float]:
        """Along-edge positions to try: the grid, its own, every contact; nearest first."""
        lo, hi = along_range(self.world, m)
        here = coords(m, self.start[m.id])[0]
        us = [lo + i * GRID for i in range(int((hi - lo) / GRID) + 1)] + [hi, here]
        us += self.contacts(m, list(obstacles) + list(avoid))
        return sorted({min(max(u, lo), hi) for u in us}, key=lambda u: (abs(u - here), u))

    def contacts(self, m: Mod, pieces) -> list[float]:
        """Along-edge positions where m's grown footprint touches a piece's side."""
        lo, hi = along_range(self.world, m)
        k = along(m)
        half = (m.w if k == 0 else m.h) / 2.0 + self.world.clearance
        us = []
        for piece in pieces:
            b = bounds(piece)
            us += [b[k] - half + m.tool[k], b[k + 2] + half + m.tool[k]]
        return sorted({min(max(u, lo), hi) for u in us})

    def places(self, m: Mod, pos: dict[str, Point], avoid: list, us: list[float] | None = None,
               without: str | None = None) -> list:
        """Valid parkings of m from pos[m] in the world pos (module ``without``
        taken out), clear of avoid: (place, its shadow, its move's region);
        ``us`` the positions to try (default :meth:`candidates`)."""
        world = self.world
        obstacles = self.obstacles(m.id, pos, without)
        s = pos[m.id]
        v = lowest(world, m)
        out = []
        for u in (self.candidates(m, obstacles, avoid) if us is None else us):
            p = point(m, u, v)
            if abs(p[0] - s[0]) <= LEN and abs(p[1] - s[1]) <= LEN:
                continue
            sh = shadow(world, m, p)
            if any(collide(sh, a) for a in avoid):
                continue
            region = path_pieces(world, m, lowest_path(world, m, s, p))
            if clear(region, obstacles):
                out.append((p, sh, region))
        return out

    def best(self, m: Mod, s: Point, g: Point, pos: dict[str, Point]) -> tuple[Point, ...]:
        obstacles = self.obstacles(m.id, pos)
        for path in candidate_paths(self.world, m, s, g):
            if all(fits(self.world, m, q) for q in path) and clear(path_pieces(self.world, m, path), obstacles):
                return path
        raise AssertionError(f"lemma 1 broken: no path for {m.id} although P* was found clear")

    def solution(self, order: list[tuple[Mod, Point]]) -> tuple:
        pos = dict(self.start)
        moves = []
        for m, p in order + [(self.R, self.goal)]:
            moves.append((m.id, self.best(m, pos[m.id], p, pos)))
            pos[m.id] = p
        return tuple(moves)

    def run(self) -> Answer:
        R, world = self.R, self.world
        if R.path is not None:
            return Answer(None, None, reason=f"{R.id} is busy")
        if R.owner is not None and R.owner != self.process:
            return Answer(None, None, reason=f"{R.id} is owned by {R.owner}")
        if not fits(world, R, self.goal):
            return Answer(None, None, reason="destination outside the workspace")
        reg = path_pieces(world, R, lowest_path(world, R, R.at, self.goal))
        self.reg = reg
        hits = [m for m in world.mods if m.id != R.id
                and not clear(reg, self.busy[m.id] if m.path is not None else [shadow(world, m, m.at)])]
        names = tuple(m.id for m in hits)
        fixed = [m.id for m in hits if not self.displaceable(m)]
        if fixed:
            return Answer(None, None, names, f"in the way and not displaceable: {', '.join(fixed)}")
        if not hits:
            return Answer("static", self.solution([]), names)
        if len(hits) > 2:
            return Answer(None, None, names, f"{len(hits)} modules in the way")
        if len(hits) == 1:
            return self.one(hits[0], names)
        return self.pair(hits[0], hits[1], names)

    def one(self, a: Mod, names) -> Answer:
        found = self.places(a, self.start, self.reg)
        if found:
            return Answer("one", self.solution([(a, found[0][0])]), names)
        for c in self.world.mods:
            if c.id == a.id or not self.displaceable(c):
                continue
            hit = self.helped(a, c, self.start)
            if hit is not None:
                return Answer("cascade", self.solution(hit), names, detail="helper")
        return Answer(None, None, names, f"no place for {a.id} within three moves")

    def helped(self, a: Mod, c: Mod, pos: dict[str, Point]):
        """A helper c moving first, then a: [(c, place), (a, place)] or None."""
        # a's parkings with c out of the world: a's parkings with c anywhere are among them.
        free = self.places(a, pos, self.reg, without=c.id)
        if not free:
            return None
        for pc, shc, _ in self.places(c, pos, self.reg):
            for pa, sha, region in free:
                if clear(region, [shc]):
                    return [(c, pc), (a, pa)]
            moved = dict(pos)
            moved[c.id] = pc
            extra = self.places(a, moved, self.reg, us=self.contacts(a, [shc]))
            if extra:
                return [(c, pc), (a, extra[0][0])]
        return None

    def pair(self, a: Mod, b: Mod, names) -> Answer:
        pa_list = self.places(a, self.start, self.reg)
        pb_list = self.places(b, self.start, self.reg)
        for pa, sha, rega in pa_list:
            for pb, shb, regb in pb_list:
                if clear(rega, [shb]) and clear(regb, [sha]):
                    return Answer("two", self.solution([(a, pa), (b, pb)]), names)
            # b's places against a's new one (contacts), still valid in the original world
            for pb, shb, regb in self.places(b, self.start, self.reg, us=self.contacts(b, [sha] + list(rega))):
                if clear(rega, [shb]) and clear(regb, [sha]):
                    return Answer("two", self.solution([(a, pa), (b, pb)]), names)
        for x, y in ((a, b), (b, a)):
            hit = self.ordered(x, y)
            if hit is not None:
                return Answer("cascade", self.solution(hit), names, detail="ordered")
        return Answer(None, None, names, f"no places for {a.id} and {b.id} within three moves")

    def ordered(self, x: Mod, y: Mod):
        """x moves first, then y: [(x, place), (y, place)] or None."""
        free = self.places(y, self.start, self.reg, without=x.id)
        if not free:
            return None
        for px, shx, _ in self.places(x, self.start, self.reg):
            for py, shy, region in free:
                if clear(region, [shx]):
                    return [(x, px), (y, py)]
            moved = dict(self.start)
            moved[x.id] = px
            extra = self.places(y, moved, self.reg, us=self.contacts(y, [shx]))
            if extra:
                return [(x, px), (y, extra[0][0])]
        return None


def solve(doc: dict, request: dict | None = None) -> Answer:
    """The oracle's answer for one request (default: the scenario's first)."""
    if request is None:
        request = doc["requests"][0]
    world = read_world(doc)
    goal = (float(request["to"][0]), float(request["to"][1]))
    return _Search(world, str(request["module"]), goal, request.get("process")).run()


def classify(doc: dict, request: dict | None = None) -> str | None:
    return solve(doc, request).kind

