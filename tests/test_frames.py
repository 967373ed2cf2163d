"""Virtual frames (§4.1): isometries that put a module's cable at the bottom."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from tests.strategies import edges, modules, workspaces
from tether.model.frames import Frame
from tether.model.world import Edge, Rect, Workspace

coords = st.floats(-5000, 5000, allow_nan=False)


@settings(max_examples=300)
@given(edges, workspaces(), coords, coords)
def test_round_trip(edge, ws, x, y):
    f = Frame.of(edge, ws)
    u, v = f.to_virtual((x, y))
    bx, by = f.to_world((u, v))
    assert math.isclose(bx, x, abs_tol=1e-9) and math.isclose(by, y, abs_tol=1e-9)
    fu, fv = f.to_virtual(f.to_world((x, y)))
    assert math.isclose(fu, x, abs_tol=1e-9) and math.isclose(fv, y, abs_tol=1e-9)


@settings(max_examples=300)
@given(edges, workspaces(), coords, coords, coords, coords)
def test_isometry_and_orientation(edge, ws, x0, y0, x1, y1):
    f = Frame.of(edge, ws)
    p, q = f.to_virtual((x0, y0)), f.to_virtual((x1, y1))
    assert math.isclose(math.dist(p, q), math.dist((x0, y0), (x1, y1)), rel_tol=1e-12, abs_tol=1e-9)
    assert f.a * f.d - f.b * f.c == 1  # a rotation, not a reflection


@given(edges, workspaces())
def test_workspace_maps_onto_virtual_workspace(edge, ws):
    f = Frame.of(edge, ws)
    r = f.rect_to_virtual(ws.rect)
    assert (r.x0, r.y0, r.x1, r.y1) == (0, 0, f.width, f.height)
    assert f.rect_to_world(r) == ws.rect


@settings(max_examples=300)
@given(st.data())
def test_own_shadow_touches_the_bottom(data):
    ws = data.draw(workspaces())
    m = data.draw(modules(ws))
    f = Frame.of(m.cable, ws)
    s = f.rect_to_virtual(m.shadow(ws))
    assert s.y0 == 0
    # And the footprint's virtual size is the frame's view of the module's size.
    fp = f.rect_to_virtual(m.footprint())
    w, h = f.size_to_virtual(m.size)
    assert math.isclose(fp.width, w) and math.isclose(fp.height, h)


@settings(max_examples=300)
@given(st.data())
def test_obstacle_edges_in_a_frame(data):
    ws = data.draw(workspaces())
    m = data.draw(modules(ws))
    planning_edge = data.draw(edges)
    f = Frame.of(planning_edge, ws)
    s = f.rect_to_virtual(m.shadow(ws))
    where = f.edge_to_virtual(m.cable)
    touching = {Edge.SOUTH: s.y0 == 0, Edge.NORTH: s.y1 == f.height,
                Edge.WEST: s.x0 == 0, Edge.EAST: s.x1 == f.width}
    assert touching[where]


@given(workspaces(), st.floats(0, 1, allow_nan=False), st.floats(0, 1, allow_nan=False))
def test_each_frame_sends_its_edge_to_v_zero(ws, s, t):
    points = {Edge.SOUTH: (s * ws.width, 0.0), Edge.NORTH: (s * ws.width, ws.height),
              Edge.WEST: (0.0, t * ws.height), Edge.EAST: (ws.width, t * ws.height)}
    for edge, p in points.items():
        assert math.isclose(Frame.of(edge, ws).to_virtual(p)[1], 0.0, abs_tol=1e-9)


def test_rect_round_trip_example():
    ws = Workspace(1200, 900)
    r = Rect(100, 200, 300, 250)
    for edge in Edge:
        f = Frame.of(edge, ws)
        assert f.rect_to_world(f.rect_to_virtual(r)) == r
