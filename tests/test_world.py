"""Shadows and overlaps against shapely, an implementation we did not write."""

from __future__ import annotations

import itertools

import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.strategies import edges, modules, workspaces
from tether.model.scenario import first_overlap
from tether.model.world import Edge, Module, Rect, Workspace, shadow_of


def oracle_shadow(m: Module, ws: Workspace) -> shapely.Polygon:
    """Footprint plus cable strip, within the platen, from the words of docs/design.md §1."""
    cx, cy = m.at[0] - m.tool[0], m.at[1] - m.tool[1]
    c = ws.clearance
    x0, x1 = cx - m.size[0] / 2 - c, cx + m.size[0] / 2 + c
    y0, y1 = cy - m.size[1] / 2 - c, cy + m.size[1] / 2 + c
    foot = shapely.box(x0, y0, x1, y1)
    strip = {
        Edge.SOUTH: shapely.box(x0, 0, x1, y0),
        Edge.NORTH: shapely.box(x0, y1, x1, ws.height),
        Edge.WEST: shapely.box(0, y0, x0, y1),
        Edge.EAST: shapely.box(x1, y0, ws.width, y1),
    }[m.cable]
    return shapely.intersection(shapely.union(foot, strip), shapely.box(0, 0, ws.width, ws.height))


def as_box(r: Rect) -> shapely.Polygon:
    return shapely.box(r.x0, r.y0, r.x1, r.y1)


@st.composite
def world(draw, max_modules: int = 6):
    ws = draw(workspaces())
    n = draw(st.integers(1, max_modules))
    return ws, [draw(modules(ws, f"m{i}")) for i in range(n)]


@settings(max_examples=300)
@given(st.data())
def test_shadow_is_footprint_plus_cable_strip(data):
    ws = data.draw(workspaces())
    m = data.draw(modules(ws))
    got = as_box(m.shadow(ws))
    want = oracle_shadow(m, ws)
    assert got.symmetric_difference(want).area <= 1e-6 * max(1.0, want.area)


@settings(max_examples=300)
@given(world(max_modules=2))
def test_overlap_means_positive_area(w):
    ws, ms = w
    if len(ms) < 2:
        return
    a, b = ms[0].shadow(ws), ms[1].shadow(ws)
    assert a.overlaps(b) == (as_box(a).intersection(as_box(b)).area > 0)


@settings(max_examples=400)
@given(world(max_modules=8))
def test_first_overlap_agrees_with_all_pairs(w):
    ws, ms = w
    tagged = [(m.id, m.shadow(ws), m.cable) for m in ms]
    polys = {m.id: oracle_shadow(m, ws) for m in ms}
    any_pair = any(polys[a].intersection(polys[b]).area > 1e-9
                   for a, b in itertools.combinations(polys, 2))
    found = first_overlap(tagged)
    assert (found is not None) == any_pair
    if found is not None:
        assert polys[found[0]].intersection(polys[found[1]]).area > 0


def test_touching_shadows_do_not_overlap():
    ws = Workspace(1000, 800)
    a = Module("a", (100, 100), Edge.SOUTH, (100, 400))
    b = Module("b", (100, 100), Edge.SOUTH, (200, 400))
    c = Module("c", (100, 100), Edge.EAST, (500, 500))   # its strip starts at x=450
    d = Module("d", (100, 100), Edge.NORTH, (500, 350))  # top of a at y=450, bottom of d at y=300
    assert not a.shadow(ws).overlaps(b.shadow(ws))
    assert first_overlap([(m.id, m.shadow(ws), m.cable) for m in (a, b, c)]) is None
    assert first_overlap([(m.id, m.shadow(ws), m.cable) for m in (a, d)]) is None
    e = Module("e", (100, 100), Edge.SOUTH, (150, 300))  # strips x in [50,150] and [100,200]
    assert set(first_overlap([(m.id, m.shadow(ws), m.cable) for m in (a, e)])) == {"a", "e"}


@given(edges)
def test_shadow_of_reaches_its_edge(edge):
    ws = Workspace(1000, 800)
    s = shadow_of(Rect(400, 300, 500, 420), edge, ws)
    touching = {Edge.SOUTH: s.y0 == 0, Edge.NORTH: s.y1 == 800, Edge.WEST: s.x0 == 0, Edge.EAST: s.x1 == 1000}
    assert touching[edge]
