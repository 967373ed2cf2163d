"""The contour kernel against shapely, and its algebra (merge = pointwise min)."""

from __future__ import annotations

import math

from hypothesis import assume, given, settings
from hypothesis import strategies as st

from tests.geometry_oracle import obstacle_region, overlap_area, shadow_poly, swept_region
from tests.strategies import edges
from tether.model.contour import Contour, envelope, envelope_incremental, flat_envelope, from_pieces, merge
from tether.model.cspace import Obstacle, Stand, Sweep, path_clear, view
from tether.model.world import Edge, Module, Workspace
from tether.model.tolerance import LENGTH
from tests.strategies import reals

# Small integer worlds: touching happens often by chance, which is the point.
CLEAR = 1e-4   # an overlap of more than this area is a collision for sure


@st.composite
def small_module(draw, ws: Workspace, ident: str, real: bool = False) -> Module:
    """A module that fits; whole millimetres, or real numbers (``real``)."""
    num = (lambda lo, hi: draw(reals(lo, hi))) if real else (lambda lo, hi: float(draw(st.integers(
        math.ceil(lo), math.floor(hi)))))
    w, h = num(10, 80), num(10, 80)
    tx, ty = num(-w // 2, w // 2), num(-h // 2, h // 2)
    cx = num(math.ceil(w / 2), math.floor(ws.width - w / 2))
    cy = num(math.ceil(h / 2), math.floor(ws.height - h / 2))
    return Module(ident, (w, h), draw(edges), (cx + tx, cy + ty), (tx, ty))


@st.composite
def placed_point(draw, m: Module, ws: Workspace):
    lo_x, hi_x = math.ceil(m.size[0] / 2), math.floor(ws.width - m.size[0] / 2)
    lo_y, hi_y = math.ceil(m.size[1] / 2), math.floor(ws.height - m.size[1] / 2)
    if draw(st.booleans()):
        cx, cy = draw(st.integers(lo_x, hi_x)), draw(st.integers(lo_y, hi_y))
    else:
        cx, cy = draw(reals(lo_x, hi_x)), draw(reals(lo_y, hi_y))
    return (cx + m.tool[0], cy + m.tool[1])


@st.composite
def scene(draw, max_obstacles: int = 5):
    """A planning module and obstacles standing or sweeping; half the scenes
    in whole millimetres, half in real numbers (sizes, tool offsets,
    positions, clearance)."""
    real = draw(st.booleans())
    if real:
        ws = Workspace(draw(reals(200, 400)), draw(reals(200, 400)), draw(st.sampled_from([0.0, 1e-9]) | reals(0, 2)))
    else:
        ws = Workspace(float(draw(st.integers(200, 400))), float(draw(st.integers(200, 400))),
                       float(draw(st.sampled_from([0, 0, 1, 2]))))
    planner = draw(small_module(ws, "p", real))
    obstacles = []
    for i in range(draw(st.integers(0, max_obstacles))):
        m = draw(small_module(ws, f"o{i}", real))
        if draw(st.booleans()):
            obstacles.append(Obstacle(m, Stand(m.at)))
        else:
            n = draw(st.integers(1, 3))
            path = [m.at] + [draw(placed_point(m, ws)) for _ in range(n)]
            if draw(st.booleans()):  # rectilinear legs, as the planner makes them
                path = [path[0]] + [(q[0], p[1]) if k % 2 == 0 else (p[0], q[1])
                                    for k, (p, q) in enumerate(zip(path, path[1:]))]
            obstacles.append(Obstacle(m, Sweep(tuple(path))))
    return ws, planner, obstacles


@settings(max_examples=400, deadline=None)
@given(scene(), st.data())
def test_point_free_agrees_with_shapely(sc, data):
    ws, p, obstacles = sc
    v = view(ws, p, obstacles)
    regions = [obstacle_region(ob, ws) for ob in obstacles]
    for _ in range(5):
        q = data.draw(placed_point(p, ws))
        area = overlap_area(shadow_poly(p, ws, q), regions)
        free = v.point_free(q)
        if area > CLEAR:
            assert not free, (q, area)
        elif area == 0.0:
            assert free, q


@settings(max_examples=300, deadline=None)
@given(scene(), st.data())
def test_segment_free_agrees_with_shapely(sc, data):
    ws, p, obstacles = sc
    v = view(ws, p, obstacles)
    regions = [obstacle_region(ob, ws) for ob in obstacles]
    for _ in range(4):
        a = data.draw(placed_point(p, ws))
        b = data.draw(st.one_of(placed_point(p, ws),
                                placed_point(p, ws).map(lambda q: (q[0], a[1])),
                                placed_point(p, ws).map(lambda q: (a[0], q[1]))))
        area = overlap_area(swept_region(p, ws, a, b), regions)
        free = v.path_free([a, b])
        if area > CLEAR:
            assert not free
        elif area == 0.0:
            assert free


@settings(max_examples=500, deadline=None)
@given(scene(), st.data())
def test_hits_names_exactly_the_obstacles_touched(sc, data):
    ws, p, obstacles = sc
    v = view(ws, p, obstacles)
    a = data.draw(placed_point(p, ws))
    b = data.draw(st.one_of(placed_point(p, ws),
                            placed_point(p, ws).map(lambda q: (a[0], q[1])),   # along the own cable
                            placed_point(p, ws).map(lambda q: (q[0], a[1]))))
    swept = swept_region(p, ws, a, b)
    hit = set(v.hits([a, b]))
    for ob in obstacles:
        area = swept.intersection(obstacle_region(ob, ws)).area
        if area > CLEAR:
            assert ob.module.id in hit
        elif area == 0.0:
            assert ob.module.id not in hit


@settings(max_examples=400, deadline=None)
@given(scene(), st.data())
def test_path_clear_answers_as_the_view_does(sc, data):
    # The start check's shortcut (no contour built) against the view's
    # contour, on rectilinear paths of up to three segments; touching
    # happens often in these small integer worlds.
    ws, p, obstacles = sc
    v = view(ws, p, obstacles)
    for _ in range(4):
        pts = [data.draw(placed_point(p, ws))]
        for _ in range(data.draw(st.integers(0, 3))):
            q = data.draw(placed_point(p, ws))
            if data.draw(st.integers(0, 5)) == 0:   # now and then a point the footprint cannot reach
                q = (q[0] + data.draw(st.sampled_from([-1, 1])) * ws.width, q[1])
            pts.append((q[0], pts[-1][1]) if data.draw(st.booleans()) else (pts[-1][0], q[1]))
        assert path_clear(ws, p, obstacles, pts) == v.path_free(pts), pts


@settings(max_examples=300, deadline=None)
@given(scene(), st.data())
def test_retraction_from_a_free_point_is_free(sc, data):
    ws, p, obstacles = sc
    v = view(ws, p, obstacles)
    q = data.draw(placed_point(p, ws))
    assume(v.point_free(q))
    x, y = v.centre(q)
    lower = data.draw(st.floats(min(v.ymin, y), y))   # a centre at ymin may map back a rounding error under it
    assert v.contour.segment_free((x, y), (x, lower))
    assert v.contour.value_at(x) >= lower


@st.composite
def contours(draw, lo=0.0, hi=100.0, ceiling=80.0):
    kind = draw(st.sampled_from(["flat", "pieces"]))
    if kind == "flat":
        notches = []
        for i in range(draw(st.integers(0, 6))):
            a = draw(st.integers(-10, 110))
            b = draw(st.integers(a + 1, 120))
            notches.append((float(a), float(b), float(draw(st.integers(-10, 90))), f"n{i}"))
        return flat_envelope(lo, hi, ceiling, notches)
    a = draw(st.integers(-20, 90))
    xs = sorted(set(draw(st.lists(st.integers(a + 1, 130), min_size=1, max_size=3))))
    pts = [a] + xs
    ys = [float(draw(st.integers(-10, 90))) for _ in pts]
    pieces = [(float(pts[k]), float(pts[k + 1]), ys[k], ys[k + 1]) for k in range(len(pts) - 1)]
    return from_pieces(lo, hi, ceiling, pieces, "s")


def sample_xs(*cs: Contour) -> list[float]:
    xs = set()
    for c in cs:
        xs.update(c.xs)
        xs.update((c.xs[i] + c.xs[i + 1]) / 2 for i in range(len(c.xs) - 1))
    xs.update(float(x) / 4 for x in range(0, 401, 7))
    return sorted(xs)


def close(a: float, b: float) -> bool:
    return abs(a - b) <= 1e-9 * (1 + abs(a) + abs(b))


@settings(max_examples=400, deadline=None)
@given(contours(), contours())
def test_merge_is_pointwise_minimum_and_commutative(f, g):
    m1, m2 = merge(f, g), merge(g, f)
    for x in sample_xs(f, g, m1):
        assert close(m1.value_at(x), min(f.value_at(x), g.value_at(x))), x
        assert close(m1.value_at(x), m2.value_at(x)), x


@settings(max_examples=200, deadline=None)
@given(st.lists(contours(), min_size=1, max_size=7))
def test_balanced_envelope_equals_incremental(cs):
    a, b = envelope(cs), envelope_incremental(cs)
    for x in sample_xs(*cs):
        want = min(c.value_at(x) for c in cs)
        assert close(a.value_at(x), want) and close(b.value_at(x), want), x


def test_touching_notches_leave_a_free_needle():
    c = flat_envelope(0, 100, 50, [(10, 40, 5, "a"), (40, 70, 5, "b")])
    assert c.value_at(40) == 50          # the point between them touches both
    assert c.value_at(39.999) == 5 and c.value_at(40.001) == 5
    assert not c.segment_free((30, 20), (50, 20))
    assert c.segment_free((40, 0), (40, 50))   # straight up the needle


def test_a_vertical_motion_through_a_sweep_joint_is_a_hit():
    from tether.model.cspace import _above_run
    run = ((0.0, 10.0, 5.0, 5.0), (10.0, 20.0, 5.0, 8.0))   # flat, then a slope: joined at x = 10
    assert _above_run(((10.0, 0.0), (10.0, 6.0)), run)       # rises above the joint value 5
    assert not _above_run(((10.0, 0.0), (10.0, 5.0)), run)   # touches it
    assert not _above_run(((0.0, 0.0), (0.0, 50.0)), run)    # the run's open end: outside


def test_hits_at_the_joint_of_a_moving_obstacle():
    ws = Workspace(1000, 800)
    p = Module("p", (100, 100), Edge.SOUTH, (450, 100))
    # o (north cable) sweeps right and up: its notch is flat, then slopes up from x = 450 (centre units).
    o = Module("o", (100, 100), Edge.NORTH, (300, 500))
    v = view(ws, p, [Obstacle(o, Sweep(((300, 500), (500, 700))))])
    # o's right side at the start, plus p's half width, less the tolerance
    # by which obstacles are narrowed (touching within LENGTH is allowed)
    joint = 300 + 50 + 50 - LENGTH
    assert joint in v.contour.xs
    assert "o" in v.hits([(joint, 100), (joint, 480)])
    assert v.hits([(joint, 100), (joint, 350)]) == ()


@settings(max_examples=300, deadline=None)
@given(st.lists(contours(), min_size=1, max_size=4), st.data())
def test_running_minimum_from_a_point_equals_minimum(cs, data):
    f = envelope(cs)
    xs = sample_xs(f)
    x0 = data.draw(st.sampled_from(xs))
    low = f.minimum_from(x0)
    for x1 in xs:
        assert close(low(x1), f.minimum(x0, x1)), (x0, x1)


@settings(max_examples=300, deadline=None)
@given(st.lists(contours(), min_size=1, max_size=4), st.data())
def test_reach_bounds_where_the_minimum_stays_above_a_floor(cs, data):
    """minimum_from(x0).reach(floor): outside the stretch it gives, the minimum
    from x0 is below the floor (displacement prunes its candidates by it)."""
    f = envelope(cs)
    xs = sample_xs(f)
    x0 = data.draw(st.sampled_from(xs))
    floor = data.draw(st.sampled_from(sorted(set(f.pv)) + [min(f.pv) - 1.0, max(f.pv) + 1.0]))
    lo, hi = f.minimum_from(x0).reach(floor)
    assert lo <= x0 <= hi
    for x1 in xs:
        if x1 < lo or x1 > hi:
            assert f.minimum(x0, x1) < floor, (x0, x1, lo, hi)


@settings(max_examples=200, deadline=None)
@given(scene(max_obstacles=6), st.data())
def test_displacement_is_the_nearest_reachable_place(sc, data):
    """ContourGeometry.displacement against its definition (issue 15): of
    the candidate places clear of the fixed modules and of the paths to
    clear (those beside the whole world's breakpoints and those beside the
    fixed modules', nearest first), to which plan() finds a path around the
    fixed modules, the one whose way there (route()) displaces the fewest
    others, then the nearest."""
    from tether.model.kinematics import Profile
    from tether.model.geometry import ContourGeometry
    ws, p, obstacles = sc
    mods = {p.id: p, **{ob.module.id: ob.module for ob in obstacles}}
    placements = {ob.module.id: ob.placement for ob in obstacles if isinstance(ob.placement, Stand)}
    fixed = {k: v for k, v in placements.items() if data.draw(st.booleans())}
    clear = [(ob.module.id, ob.placement) for ob in obstacles if isinstance(ob.placement, Sweep)]
    geo = ContourGeometry(ws, mods, Profile.from_pairs([[2000, 400], [1000, 800]]))
    near = geo._costed_places(p.id, p.at, placements, clear)
    seen = {q for _, q in near}
    pool = sorted(near + [cq for cq in geo._costed_places(p.id, p.at, fixed, clear) if cq[1] not in seen],
                  key=lambda cq: cq[0])
    ranked = [(len(geo.route(p.id, p.at, q, placements, fixed)[1]), k, q)
              for k, (_, q) in enumerate(pool) if geo.plan(p.id, p.at, q, fixed).found]
    want = min(ranked)[2] if ranked else None
    if not geo.plan(p.id, p.at, p.at, fixed).found:
        want = None   # the module itself stands in collision: nowhere to go
    assert geo.displacement(p.id, p.at, placements, clear, fixed) == want


def test_a_sweep_whose_clearance_pokes_past_the_edge_reaches_past_the_clipped_hull():
    """Found by Hypothesis: o's grown footprint pokes 2 mm past the west edge
    at its start; the shadows on its way still reach past the line between
    the clipped end shadows' corners, and p, retracting along its cable,
    crosses them (area about 1 mm^2). The oracle sweeps unclipped shadows
    and clips the hull, as the kernel does."""
    ws = Workspace(200.0, 347.0, 2.0)
    p = Module("p", (80.0, 10.0), Edge.SOUTH, (40.0, 5.0))
    o = Module("o0", (10.0, 10.0), Edge.NORTH, (5.0, 342.0))
    ob = Obstacle(o, Sweep(((5.0, 342.0), (150.0, 5.0))))
    area = swept_region(p, ws, (40.0, 5.0), (40.0, 135.0)).intersection(obstacle_region(ob, ws)).area
    assert area > 0.5
    assert view(ws, p, [ob]).hits([(40.0, 5.0), (40.0, 135.0)]) == ("o0",)
