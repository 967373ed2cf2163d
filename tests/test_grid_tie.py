"""The spec's grid geometry tied to the contour geometry (issue 16).

Conformance checks the model against TLC with the grid geometry
(verify/grid.py), a transcription of the spec's operators; nothing else
ties that grid to the contour geometry the daemon runs. Here the two meet
on grid-aligned worlds: a cell is CELL mm square, a module's footprint a
square a little smaller than a cell (grown by the clearance, still less
than a cell), standing at a cell's centre. On such worlds a module's
shadow in the one is its shadow in the other, cell for cell, so the two
must agree on which modules clash, whether a path of cells is free, which
modules it hits, and whether a module can get from one cell to another:
a slip in either geometry (or in the transcription) that shows on cells
fails here.

Plans: the contour planner's depths are a continuum and the grid's are
whole rows, but on these worlds every ceiling a module meets lets the
row below it through, so the two find a path in exactly the same cases.
The one difference by design: a straight request between cells that share
no row or column is a diagonal for the contour planner and has no
candidate in the grid. The grid's path, when it has one, is free in the
contour geometry, and the contour's, when it runs along rows and columns
of cell centres, is free in the grid. Displacement: a cell the grid would
displace a module to is a place the contour geometry accepts (free of the
requester's sweep and of every fixed module, and reachable around the
fixed ones), and when the grid finds one the contour geometry finds one.
"""

from __future__ import annotations

from hypothesis import assume, given, settings
from hypothesis import strategies as st

from tether.model.cspace import Stand, Sweep
from tether.model.geometry import ContourGeometry
from tether.model.kinematics import Profile
from tether.model.world import Edge, Module, Workspace
from tether.verify.grid import NO_CELL, Grid, GridGeometry

CELL = 100.0        # mm a cell
SIDE = 80.0         # mm a footprint (square); with the clearance, 90 < CELL
CLEARANCE = 5.0
CABLES = ("south", "north", "west", "east")


def mm(c) -> tuple[float, float]:
    return ((c[0] + 0.5) * CELL, (c[1] + 0.5) * CELL)


@st.composite
def worlds(draw):
    """A grid-aligned world: its size, each module's cable and cell, no two
    shadows meeting (the spec's Init). Built module by module, each on a
    cell its shadow leaves free, so nothing is drawn to be thrown away."""
    w, h = draw(st.integers(2, 5)), draw(st.integers(2, 5))
    cable: dict[str, str] = {}
    at: dict[str, tuple[int, int]] = {}
    for k in range(draw(st.integers(2, 4))):
        mid, edge = f"m{k}", draw(st.sampled_from(CABLES))
        grid = Grid(w, h, {**cable, mid: edge})
        free = [c for c in grid.cells() if not any(grid.shadow(mid, c) & grid.shadow(o, at[o]) for o in at)]
        if free:
            cable[mid], at[mid] = edge, draw(st.sampled_from(free))
    assume(len(at) >= 2)   # seldom false: a first module's shadow can fill a 2-wide grid
    grid = Grid(w, h, cable)
    modules = {m: Module(m, (SIDE, SIDE), Edge(cable[m]), mm(at[m])) for m in at}
    contour = ContourGeometry(Workspace(w * CELL, h * CELL, CLEARANCE), modules,
                              Profile.from_pairs([[2000, 400], [1000, 800]]))
    return grid, GridGeometry(grid), contour, at


def cell_in(draw, grid: Grid):
    return (draw(st.integers(0, grid.width - 1)), draw(st.integers(0, grid.height - 1)))


def stands(at: dict, without: str, unit=mm) -> dict:
    return {m: Stand(unit(c)) for m, c in at.items() if m != without}


def a_move(data, world):
    """A module to move, a cell to move it to, and the others standing, in both geometries' terms."""
    grid, _, _, at = world
    mover = data.draw(st.sampled_from(sorted(at)))
    return mover, cell_in(data.draw, grid), stands(at, mover, unit=lambda c: c), stands(at, mover)


@settings(max_examples=300, deadline=None)
@given(worlds(), st.data())
def test_shadows_clash_in_both_or_in_neither(world, data):
    grid, gg, cg, at = world
    a = data.draw(st.sampled_from(sorted(at)))
    b = data.draw(st.sampled_from(sorted(set(at) - {a})))
    ca, cb = cell_in(data.draw, grid), cell_in(data.draw, grid)
    assert gg.clash(a, ca, b, cb) == cg.clash(a, mm(ca), b, mm(cb))


@settings(max_examples=300, deadline=None)
@given(worlds(), st.data())
def test_a_path_of_cells_is_free_and_hits_the_same_modules_in_both(world, data):
    grid, gg, cg, at = world
    mover, to, others_g, others_c = a_move(data, world)
    if data.draw(st.booleans()):   # one of the others on the move, along a path of its own
        other = data.draw(st.sampled_from(sorted(others_g)))
        its = grid.candidates(other, at[other], cell_in(data.draw, grid), False)
        if its:
            path = data.draw(st.sampled_from(its))
            others_g[other], others_c[other] = Sweep(tuple(path)), Sweep(tuple(mm(c) for c in path))
    for path in grid.candidates(mover, at[mover], to, False):
        points = [mm(c) for c in path]
        assert gg.path_free(mover, path, others_g) == cg.path_free(mover, points, others_c), path
        assert set(gg.hits(mover, path, others_g)) == set(cg.hits(mover, points, others_c)), path


@settings(max_examples=300, deadline=None)
@given(worlds(), st.data())
def test_the_grids_plan_is_a_plan_of_the_contour_geometry(world, data):
    grid, gg, cg, at = world
    mover, to, others_g, others_c = a_move(data, world)
    straight = data.draw(st.booleans())
    g = gg.plan(mover, at[mover], to, others_g, straight_line=straight)
    c = cg.plan(mover, mm(at[mover]), mm(to), others_c, straight_line=straight)
    if g.found:
        assert c.found, (g.path, c.status)
        assert cg.path_free(mover, [mm(p) for p in g.path], others_c)
    if not straight:
        assert g.found == c.found, (c.path, c.shape)
    if straight and grid.straight_candidates(at[mover], to):   # one candidate in both: the same answer
        assert c.found == g.found, (g.path, c.status)
    if c.found:   # what the contour geometry found, on cells and axis-aligned (the grid has no diagonal), is
        cells = [(round(p[0] / CELL - 0.5), round(p[1] / CELL - 0.5)) for p in c.path]   # free in the grid too
        if all(mm(q) == p for q, p in zip(cells, c.path)) and \
                all(p[0] == q[0] or p[1] == q[1] for p, q in zip(cells, cells[1:])):
            assert gg.path_free(mover, cells, others_g)


@settings(max_examples=200, deadline=None)
@given(worlds(), st.data())
def test_a_cell_the_grid_displaces_to_is_a_place_the_contour_geometry_accepts(world, data):
    grid, gg, cg, at = world
    mids = sorted(at)
    module = data.draw(st.sampled_from(mids))
    fixed = set(data.draw(st.lists(st.sampled_from([m for m in mids if m != module]), unique=True)))
    requester = data.draw(st.sampled_from([m for m in mids if m != module]))
    goal = cell_in(data.draw, grid)
    sweep = grid.plan_path(requester, at[requester], goal, frozenset(), False)
    assume(sweep)
    clear_g = [(requester, Sweep(tuple(sweep)))]
    clear_c = [(requester, Sweep(tuple(mm(c) for c in sweep)))]
    pl_g, pl_c = stands(at, module, unit=lambda c: c), stands(at, module)
    fixed_g = {m: pl_g[m] for m in fixed}
    fixed_c = {m: pl_c[m] for m in fixed}
    place = gg.displacement(module, at[module], pl_g, clear_g, fixed_g)
    found = cg.displacement(module, mm(at[module]), pl_c, clear_c, fixed_c)
    if place is None:
        return
    assert place != NO_CELL
    assert found is not None, place
    p = mm(place)
    # free of the requester's sweep and of every fixed module, and reachable around the fixed ones
    assert cg.path_free(module, [p], {**fixed_c, **dict(clear_c)})
    assert cg.plan(module, mm(at[module]), p, fixed_c).found


def test_both_find_the_retraction_to_the_cable_edge_when_only_it_is_free():
    # m0 (cable south) from (0, 2) to (2, 2); m1 (cable north) at (1, 1)
    # hangs its shadow down to row 1: only the retraction to row 0 passes
    # under it. Random worlds this small seldom need the deepest one.
    grid = Grid(3, 3, {"m0": "south", "m1": "north"})
    at = {"m0": (0, 2), "m1": (1, 1)}
    modules = {m: Module(m, (SIDE, SIDE), Edge(grid.cable[m]), mm(at[m])) for m in at}
    cg = ContourGeometry(Workspace(3 * CELL, 3 * CELL, CLEARANCE), modules,
                         Profile.from_pairs([[2000, 400], [1000, 800]]))
    g = GridGeometry(grid).plan("m0", at["m0"], (2, 2), {"m1": Stand(at["m1"])})
    c = cg.plan("m0", mm(at["m0"]), mm((2, 2)), {"m1": Stand(mm(at["m1"]))})
    assert g.path == ((0, 2), (0, 0), (2, 0), (2, 2))
    assert c.found and min(p[1] for p in c.path) < CELL   # its across segment in row 0 too
