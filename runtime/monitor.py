"""The independent safety check: real shadow rectangles, nothing of the kernel.

The contour kernel decides where modules may go; this module only asks
whether, at a given instant, two modules' shadows overlap. It shares no code
with the kernel, the frames or the world model's shadow (docs/design.md §7: the
safety monitor must be independent of what it monitors): a shadow is
computed here from the module's size, tool offset, cable edge and the
workspace's clearance, straight from docs/design.md §1, and positions come from
the closed-form kinematics of the moves as recorded (Commit paths, Start
times). Only the tolerance rule is shared (tolerance.py), since the rule is
what both sides must agree on.

:class:`Monitor` replays a trace's motions and samples every instant
``step`` apart (and every motion's end) for overlapping shadows; the soak
and the tests use it on every trace, and the daemon's monitor will use it on
the controller's positions.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from tether.model.kinematics import Profile, path_time, position_at
from tether.model.tolerance import LENGTH, boxes_collide

Box = tuple[float, float, float, float]


@dataclass(frozen=True, slots=True)
class Body:
    """What the monitor knows of a module: its shape and cable."""

    size: tuple[float, float]
    cable: str
    tool: tuple[float, float]


def shadow(body: Body, at: tuple[float, float], width: float, height: float, clearance: float) -> Box:
    """The shadow box (x0, y0, x1, y1): footprint grown by the clearance,
    extended to the cable edge, clipped to the workspace (docs/design.md §1)."""
    cx, cy = at[0] - body.tool[0], at[1] - body.tool[1]
    x0, x1 = cx - body.size[0] / 2 - clearance, cx + body.size[0] / 2 + clearance
    y0, y1 = cy - body.size[1] / 2 - clearance, cy + body.size[1] / 2 + clearance
    if body.cable == "south":
        y0 = 0.0
    elif body.cable == "north":
        y1 = height
    elif body.cable == "west":
        x0 = 0.0
    else:
        x1 = width
    return (max(x0, 0.0), max(y0, 0.0), min(x1, width), min(y1, height))


def collisions(bodies: Mapping[str, Body], positions: Mapping[str, tuple[float, float]], width: float,
               height: float, clearance: float, memo: dict | None = None) -> list[tuple[str, str]]:
    """The pairs of modules whose shadows overlap at these positions (the
    daemon's check every tick, at the controller's reported positions).
    ``memo`` (the caller's): each module's last shadow, by where it stood;
    most modules stand still from one tick to the next."""
    if memo is None:
        boxes = [(mid, shadow(bodies[mid], positions[mid], width, height, clearance)) for mid in bodies]
    else:
        boxes = []
        for mid in bodies:
            at = positions[mid]
            seen = memo.get(mid)
            if seen is None or seen[0] != at:
                seen = memo[mid] = (at, shadow(bodies[mid], at, width, height, clearance))
            boxes.append((mid, seen[1]))
    # Sweep and prune: in order of left edges, a box is compared only with
    # those whose left edge comes before its right edge by more than the
    # tolerance (a later one cannot overlap it by more, in floating point
    # too: a2 - b0 only falls as b0 grows). The pairs come out as the plain
    # all-pairs comparison gives them, in module order.
    order = sorted(range(len(boxes)), key=lambda k: boxes[k][1][0])
    pairs = []
    for n, i in enumerate(order):
        ra = boxes[i][1]
        for j in order[n + 1:]:
            rb = boxes[j][1]
            if not ra[2] - rb[0] > LENGTH:
                break
            if boxes_collide(ra, rb):
                pairs.append((i, j) if i < j else (j, i))
    return [(boxes[i][0], boxes[j][0]) for i, j in sorted(pairs)]


TRACKING = 2.0   # mm: how far a module may be from where its recorded motion puts it


def tracking_errors(expected: Mapping[str, tuple[float, float]], reported: Mapping[str, tuple[float, float]],
                    limit: float = TRACKING) -> list[tuple[str, float]]:
    """The modules further than ``limit`` from where they should be (a module
    drifting off its path or its place, a module that stalled), worst first."""
    off = []
    for mid, (x, y) in expected.items():
        rx, ry = reported[mid]
        err = math.hypot(rx - x, ry - y)
        if err > limit:
            off.append((mid, err))
    return sorted(off, key=lambda o: -o[1])


@dataclass(frozen=True, slots=True)
class Collision:
    t: float
    a: str
    b: str

    def __str__(self) -> str:
        return f"collision between {self.a} and {self.b} at t={self.t:.6f}"


@dataclass
class _Motion:
    path: tuple[tuple[float, float], ...]
    start: float
    end: float


class Monitor:
    """Replays a trace's motions and checks every sampled instant."""

    def __init__(self, doc: Mapping, step: float = 0.005) -> None:
        ws = doc["workspace"]
        self.width, self.height = float(ws["width"]), float(ws["height"])
        self.clearance = float(ws.get("clearance", 0.0))
        self.profile = Profile.from_pairs(doc["profile"])
        self.step = step
        self.bodies: dict[str, Body] = {}
        self.rest: dict[str, tuple[float, float]] = {}
        self.motions: dict[str, _Motion] = {}
        for m in doc["modules"]:
            tool = m.get("tool", [0.0, 0.0])
            self.bodies[m["id"]] = Body((float(m["size"][0]), float(m["size"][1])), m["cable"],
                                        (float(tool[0]), float(tool[1])))
            self.rest[m["id"]] = (float(m["at"][0]), float(m["at"][1]))
            if m.get("path"):
                self._begin(m["id"], [tuple(map(float, p)) for p in m["path"]], 0.0)
        self.collisions: list[Collision] = []
        self.now = 0.0
        self.module_seconds = 0.0
        self._planned: dict[str, tuple[str, tuple]] = {}    # move -> (module, path)

    def _begin(self, module: str, path, start: float) -> None:
        path = tuple(path)
        self.motions[module] = _Motion(path, start, start + path_time(self.profile, path))

    def position(self, module: str, t: float) -> tuple[float, float]:
        mo = self.motions.get(module)
        if mo is None:
            return self.rest[module]
        return position_at(self.profile, mo.path, t - mo.start)

    def check(self, t: float) -> Collision | None:
        """The first pair of modules whose shadows overlap at time t."""
        hits = collisions(self.bodies, {mid: self.position(mid, t) for mid in self.bodies},
                          self.width, self.height, self.clearance)
        return Collision(t, *hits[0]) if hits else None

    def advance(self, t: float) -> None:
        """Sample (now, t] every ``step`` and at every motion's end; motions
        that have ended come to rest."""
        while True:
            ends = sorted(mo.end for mo in self.motions.values())
            stop = min([e for e in ends if e <= t] + [t])
            n = max(1, math.ceil((stop - self.now) / self.step)) if stop > self.now else 0
            for k in range(1, n + 1):
                ts = stop if k == n else self.now + k * self.step
                hit = self.check(ts)
                if hit is not None and not any((c.a, c.b) == (hit.a, hit.b) for c in self.collisions):
                    self.collisions.append(hit)
            self.now = max(self.now, stop)
            for mid, mo in list(self.motions.items()):
                if mo.end <= stop:
                    self.module_seconds += mo.end - max(mo.start, 0.0)
                    self.rest[mid] = mo.path[-1]
                    del self.motions[mid]
            if stop >= t:
                return

    def feed(self, events: Iterable[Mapping]) -> list[Collision]:
        """Replay trace events (docs/design.md §8); the collisions found."""
        for ev in events:
            self.advance(float(ev["t"]))
            action = ev["action"]
            if action == "Commit":
                self._planned[ev["move"]] = (ev["module"], tuple(tuple(map(float, p)) for p in ev["path"]))
            elif action == "Start":
                module, path = self._planned.pop(ev["move"])
                self._begin(module, path, float(ev["t"]))
        ends = [mo.end for mo in self.motions.values()]
        if ends:
            self.advance(max(ends))
        return self.collisions
