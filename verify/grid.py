"""Grid geometry: the TLA+ spec's geometry, operator for operator (spec/Workcell.tla).

The conformance tests run the scheduler of :mod:`tether.model.scheduler`
with this geometry instead of the contour one, and compare every step with
TLC's state graph. So each function here mirrors one operator of the spec
(named in its docstring) and must stay a transcription of it: cells are
``(x, y)`` integer pairs on a ``width x height`` grid, a module's footprint
is one cell, its shadow that cell plus the strip of cells to its cable edge,
a path a sequence of via points, and the cells it sweeps the shadows of
every cell on it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from tether.model.cspace import Placement, Stand, Sweep
from tether.model.planner import Plan, PlanStatus
from tether.model.tolerance import LENGTH

Cell = tuple[int, int]
NO_CELL: Cell = (-1, -1)


@dataclass(frozen=True, slots=True)
class Grid:
    width: int
    height: int
    cable: Mapping[str, str]          # module -> "south" | "north" | "east" | "west"

    def cells(self) -> list[Cell]:
        return [(x, y) for x in range(self.width) for y in range(self.height)]

    def depth(self, m: str, c: Cell) -> int:
        """spec: Depth"""
        edge = self.cable[m]
        if edge == "south":
            return c[1]
        if edge == "north":
            return self.height - 1 - c[1]
        if edge == "west":
            return c[0]
        return self.width - 1 - c[0]

    def across(self, m: str, c: Cell) -> int:
        """spec: Across"""
        return c[0] if self.cable[m] in ("south", "north") else c[1]

    def frame_cell(self, m: str, a: int, d: int) -> Cell:
        """spec: FrameCell"""
        edge = self.cable[m]
        if edge == "south":
            return (a, d)
        if edge == "north":
            return (a, self.height - 1 - d)
        if edge == "west":
            return (d, a)
        return (self.width - 1 - d, a)

    def shadow(self, m: str, c: Cell) -> frozenset[Cell]:
        """spec: Shadow"""
        a = self.across(m, c)
        return frozenset(self.frame_cell(m, a, d) for d in range(self.depth(m, c) + 1))

    @staticmethod
    def segment_cells(a: Cell, b: Cell) -> set[Cell]:
        """spec: SegmentCells"""
        if a[0] == b[0]:
            lo, hi = sorted((a[1], b[1]))
            return {(a[0], y) for y in range(lo, hi + 1)}
        lo, hi = sorted((a[0], b[0]))
        return {(x, a[1]) for x in range(lo, hi + 1)}

    def path_cells(self, path: Sequence[Cell]) -> set[Cell]:
        """spec: PathCells"""
        if len(path) == 1:
            return {path[0]}
        out: set[Cell] = set()
        for p, q in zip(path, path[1:]):
            out |= self.segment_cells(p, q)
        return out

    @staticmethod
    def cell_seq(path: Sequence[Cell]) -> tuple[Cell, ...]:
        """spec: CellSeq — the cells passed along path, in order"""
        out = [tuple(path[0])]
        for p, q in zip(path, path[1:]):
            dx, dy = (q[0] > p[0]) - (q[0] < p[0]), (q[1] > p[1]) - (q[1] < p[1])
            n = abs(q[0] - p[0]) + abs(q[1] - p[1])
            out += [(p[0] + dx * k, p[1] + dy * k) for k in range(1, n + 1)]
        return tuple(out)

    def swept(self, m: str, path: Sequence[Cell]) -> frozenset[Cell]:
        """spec: Swept"""
        out: set[Cell] = set()
        for c in self.path_cells(path):
            out |= self.shadow(m, c)
        return frozenset(out)

    @staticmethod
    def straight_candidates(src: Cell, dest: Cell) -> list[tuple[Cell, ...]]:
        """spec: StraightCandidates"""
        if src == dest:
            return [(src,)]
        if src[0] == dest[0] or src[1] == dest[1]:
            return [(src, dest)]
        return []

    @staticmethod
    def l_candidates(src: Cell, dest: Cell) -> list[tuple[Cell, ...]]:
        """spec: LCandidates (x first, then y first)"""
        if src[0] != dest[0] and src[1] != dest[1]:
            return [(src, (dest[0], src[1]), dest), (src, (src[0], dest[1]), dest)]
        return []

    def retract_candidates(self, m: str, src: Cell, dest: Cell) -> list[tuple[Cell, ...]]:
        """spec: RetractCandidates (least retraction first)"""
        a1, a2 = self.across(m, src), self.across(m, dest)
        k = min(self.depth(m, src), self.depth(m, dest))
        if a1 == a2:
            return []
        return [(src, self.frame_cell(m, a1, k - i), self.frame_cell(m, a2, k - i), dest) for i in range(1, k + 1)]

    def candidates(self, m: str, src: Cell, dest: Cell, straight: bool) -> list[tuple[Cell, ...]]:
        """spec: Candidates"""
        if straight:
            return self.straight_candidates(src, dest)
        return self.straight_candidates(src, dest) + self.l_candidates(src, dest) + self.retract_candidates(m, src, dest)

    def plan_path(self, m: str, src: Cell, dest: Cell, blocked: frozenset[Cell] | set[Cell],
                  straight: bool) -> tuple[Cell, ...]:
        """spec: PlanPath — the first candidate whose swept cells avoid blocked, or ()."""
        for cand in self.candidates(m, src, dest, straight):
            if not (self.swept(m, cand) & blocked):
                return cand
        return ()

    def lowest_path(self, m: str, src: Cell, dest: Cell) -> tuple[Cell, ...]:
        """spec: LowestPath"""
        a1, a2 = self.across(m, src), self.across(m, dest)
        if src == dest:
            return (src,)
        if a1 == a2:
            return (src, dest)
        down = () if self.depth(m, src) == 0 else (self.frame_cell(m, a1, 0),)
        up = () if self.depth(m, dest) == 0 else (self.frame_cell(m, a2, 0),)
        return (src, *down, *up, dest)

    def route(self, m: str, src: Cell, dest: Cell, fixed_blocked: frozenset[Cell] | set[Cell],
              straight: bool) -> tuple[Cell, ...]:
        """spec: Route"""
        cand = self.straight_candidates(src, dest) if straight else [self.lowest_path(m, src, dest)]
        if cand and not (self.swept(m, cand[0]) & fixed_blocked):
            return cand[0]
        return ()

    @staticmethod
    def displacement_key(frm: Cell, c: Cell) -> int:
        """spec: DisplacementKey"""
        return (abs(c[0] - frm[0]) + abs(c[1] - frm[1])) * 10000 + c[0] * 100 + c[1]

    def displacement_destination(self, o: str, frm: Cell, at: Mapping[str, Cell], fixed: set[str],
                                 reserved: set[Cell]) -> Cell:
        """spec: DisplacementDestination"""
        fixed_blocked = set().union(*(self.shadow(n, at[n]) for n in fixed if n != o))
        others = [n for n in at if n not in fixed and n != o]
        best: tuple[int, Cell] | None = None
        for c in self.cells():
            way = self.route(o, frm, c, fixed_blocked, False)
            if (self.shadow(o, c) & (reserved | fixed_blocked)) or not way:
                continue
            sw = self.swept(o, way)
            disturbed = sum(1 for n in others if self.shadow(n, at[n]) & sw)
            rank = disturbed * 100000000 + self.displacement_key(frm, c)   # spec: Rank
            if best is None or rank < best[0]:
                best = (rank, c)
        return NO_CELL if best is None else best[1]


@dataclass(frozen=True, slots=True)
class GridGeometry:
    """The scheduler's Geometry (tether.model.geometry.Geometry) on the spec's grid."""

    grid: Grid

    def _cells(self, mid: str, pl: Placement) -> frozenset[Cell]:
        if isinstance(pl, Stand):
            return self.grid.shadow(mid, cell_of(pl.at))
        return self.grid.swept(mid, [cell_of(p) for p in pl.path])

    def _blocked(self, module: str, placements: Mapping[str, Placement]) -> set[Cell]:
        out: set[Cell] = set()
        for mid, pl in placements.items():
            if mid != module:
                out |= self._cells(mid, pl)
        return out

    def inside(self, module: str, at) -> bool:
        """spec: r.dest \\in Cell"""
        x, y = at
        return float(x).is_integer() and float(y).is_integer() and 0 <= x < self.grid.width and 0 <= y < self.grid.height

    def plan(self, module: str, start, goal, placements, straight_line: bool = False) -> Plan:
        path = self.grid.plan_path(module, cell_of(start), cell_of(goal), self._blocked(module, placements), straight_line)
        if not path:
            return Plan(PlanStatus.OCCUPIED, shape="none")
        return Plan(PlanStatus.FOUND, tuple(path), float(len(path) - 1), shape="grid")

    def path_free(self, module: str, path, placements) -> bool:
        return not (self.grid.swept(module, [cell_of(p) for p in path]) & self._blocked(module, placements))

    def hits(self, module: str, path, placements) -> tuple[str, ...]:
        sw = self.grid.swept(module, [cell_of(p) for p in path])
        return tuple(mid for mid, pl in placements.items() if mid != module and self._cells(mid, pl) & sw)

    def route(self, module: str, start, goal, placements, fixed, straight_line: bool = False):
        """spec: Route, and the free modules it hits (Visit's obstructing)"""
        path = self.grid.route(module, cell_of(start), cell_of(goal), self._blocked(module, fixed), straight_line)
        if not path:
            return Plan(PlanStatus.OCCUPIED, shape="none"), ()
        found = Plan(PlanStatus.FOUND, tuple(path), float(len(path) - 1), shape="grid")
        return found, tuple(m for m in self.hits(module, found.path, placements) if m not in fixed)

    def clash(self, module: str, at, other: str, other_at) -> bool:
        return bool(self.grid.shadow(module, cell_of(at)) & self.grid.shadow(other, cell_of(other_at)))

    def displacement(self, module: str, at, placements, clear: Sequence[tuple[str, Sweep]], fixed):
        reserved: set[Cell] = set()
        for mid, sw in clear:
            reserved |= self._cells(mid, sw)
        where = {mid: cell_of(pl.at) for mid, pl in placements.items() if isinstance(pl, Stand)}
        dest = self.grid.displacement_destination(module, cell_of(at), where, set(fixed) & set(where), reserved)
        return None if dest == NO_CELL else dest


def cell_of(p) -> Cell:
    """The cell a point stands on. The grid knows cells only: a point off
    every cell (a module between two, part-way through a motion) is an
    error, never rounded into one."""
    x, y = round(p[0]), round(p[1])
    if abs(p[0] - x) > LENGTH or abs(p[1] - y) > LENGTH:
        raise ValueError(f"the grid geometry has no cell at {tuple(p)!r}")
    return (int(x), int(y))
