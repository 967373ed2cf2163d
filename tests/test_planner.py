"""The planner (§5): returned paths are free by shapely, and it is complete."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from tests.geometry_oracle import obstacle_region, overlap_area, shadow_poly, swept_region
from tests.test_contour import CLEAR, placed_point, scene
from tether.model.cspace import Obstacle, Stand, view
from tether.model.kinematics import Profile
from tether.model.planner import PlanStatus, plan
from tether.model.tolerance import LENGTH
from tether.model.world import Edge, Module, Workspace

PROFILE = Profile.from_pairs([[2000, 400], [1000, 800]])


def path_area(m, ws, path, regions) -> float:
    if len(path) == 1:
        return overlap_area(shadow_poly(m, ws, path[0]), regions)
    return max(overlap_area(swept_region(m, ws, p, q), regions) for p, q in zip(path, path[1:]))


def densely(m, ws, path, regions, step=2.0) -> float:
    worst = 0.0
    for p, q in zip(path, path[1:]):
        n = max(1, math.ceil(math.dist(p, q) / step))
        for k in range(n + 1):
            t = k / n
            at = (p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]))
            assert m.fits(ws, at) or min(ws.width - m.footprint(at).x1, m.footprint(at).x0,
                                         ws.height - m.footprint(at).y1, m.footprint(at).y0) >= -LENGTH
            worst = max(worst, overlap_area(shadow_poly(m, ws, at), regions))
    return worst


@settings(max_examples=300, deadline=None)
@given(scene(), st.data())
def test_every_returned_path_is_free_and_reasonable(sc, data):
    ws, m, obstacles = sc
    v = view(ws, m, obstacles)
    regions = [obstacle_region(ob, ws) for ob in obstacles]
    assume_start_free = overlap_area(shadow_poly(m, ws, m.at), regions) == 0.0
    goal = data.draw(placed_point(m, ws))
    result = plan(v, m.at, goal, PROFILE)
    if not assume_start_free or result.path is None:
        return
    path = result.path
    assert path[0] == m.at and path[-1] == goal     # exactly, by construction
    assert 1 <= len(path) <= 4
    if result.shape != "straight":   # L and retract legs are exactly axis-parallel in the world
        assert all(p[0] == q[0] or p[1] == q[1] for p, q in zip(path, path[1:])), path
    assert path_area(m, ws, path, regions) <= CLEAR
    assert densely(m, ws, path, regions) <= CLEAR
    xs = [v.centre(p)[0] for p in path]
    assert xs == sorted(xs) or xs == sorted(xs, reverse=True)   # reasonable (§4.2.3)
    for p, q in zip(path, path[1:]):
        assert p != q


def oracle_candidates(v, m, start, goal):
    """Straight, both L-shapes, retract-across-extend at every integer height."""
    s, g = v.centre(start), v.centre(goal)
    yield [start, goal]
    for via in ((g[0], s[1]), (s[0], g[1])):
        yield [start, v.point_of_interest(via), goal]
    top = min(s[1], g[1])
    y = math.floor(top)
    while y >= v.ymin:
        yield [start, v.point_of_interest((s[0], y)), v.point_of_interest((g[0], y)), goal]
        y -= 1
    yield [start, v.point_of_interest((s[0], v.ymin)), v.point_of_interest((g[0], v.ymin)), goal]


@settings(max_examples=150, deadline=None)
@given(scene(max_obstacles=4), st.data())
def test_complete_for_straight_l_and_retract_paths(sc, data):
    ws, m, obstacles = sc
    v = view(ws, m, obstacles)
    regions = [obstacle_region(ob, ws) for ob in obstacles]
    goal = data.draw(placed_point(m, ws))
    result = plan(v, m.at, goal, PROFILE)
    if overlap_area(shadow_poly(m, ws, m.at), regions) > 0.0:
        return
    if goal == m.at:
        assert result.path == (m.at,)
        return
    for cand in oracle_candidates(v, m, m.at, goal):
        if path_area(m, ws, cand, regions) == 0.0:
            assert result.path is not None, (cand, result.reason)
            return


@settings(max_examples=200, deadline=None)
@given(scene(), st.data())
def test_straight_line_is_honoured(sc, data):
    ws, m, obstacles = sc
    v = view(ws, m, obstacles)
    goal = data.draw(placed_point(m, ws))
    result = plan(v, m.at, goal, PROFILE, straight_line=True)
    if result.path is not None:
        assert len(result.path) <= 2
    else:
        assert result.status in (PlanStatus.STRAIGHT_BLOCKED, PlanStatus.OCCUPIED,
                                 PlanStatus.START_BLOCKED, PlanStatus.OUTSIDE)


@settings(max_examples=200, deadline=None)
@given(scene(), st.data())
def test_candidates_ranked_by_kinematic_time(sc, data):
    ws, m, obstacles = sc
    v = view(ws, m, obstacles)
    regions = [obstacle_region(ob, ws) for ob in obstacles]
    goal = data.draw(placed_point(m, ws))
    result = plan(v, m.at, goal, PROFILE)
    if result.path is None or len(result.path) < 2:
        return
    from tether.model.kinematics import path_time
    for cand in list(oracle_candidates(v, m, m.at, goal))[:3]:
        if path_area(m, ws, cand, regions) == 0.0:
            assert result.time <= path_time(PROFILE, cand) + 1e-9


# --- degenerate cases --------------------------------------------------------

WS = Workspace(1000, 800)


def mod(ident, at, cable=Edge.SOUTH, size=(100, 100)):
    return Module(ident, size, cable, at)


def plan_for(m, others, goal, **kw):
    return plan(view(WS, m, [Obstacle(o, Stand(o.at)) for o in others]), m.at, goal, PROFILE, **kw)


def test_goal_equals_start_is_a_zero_length_path():
    m = mod("m", (300, 300))
    r = plan_for(m, [], (300, 300))
    assert r.path == ((300, 300),) and r.time == 0.0


def test_touching_shadows_are_not_collisions():
    m = mod("m", (100, 300))
    o = mod("o", (300, 300))           # o's strip spans x in [250, 350]
    r = plan_for(m, [o], (200, 300))   # m's footprint ends at x = 250: touching
    assert r.path == ((100, 300), (200, 300))


def test_obstacle_at_the_workspace_edge():
    m = mod("m", (100, 600))
    o = mod("o", (950, 400), cable=Edge.EAST)   # against the east edge
    r = plan_for(m, [o], (800, 600))
    assert r.found
    assert plan_for(m, [o], (950, 400)).status is PlanStatus.OCCUPIED


def test_a_module_that_splits_the_workspace():
    m = mod("m", (100, 300))
    wall = mod("wall", (500, 300), cable=Edge.SOUTH)   # south-cabled: its strip cuts m's frame in two
    r = plan_for(m, [wall], (900, 300))
    assert r.status is PlanStatus.SPLIT and r.blockers == ("wall",)
    assert r.reason == "workspace split by wall"


def test_retract_across_extend_around_a_north_obstacle():
    m = mod("m", (100, 600))
    o = mod("o", (500, 650), cable=Edge.NORTH)        # hangs from the top down to y = 600
    r = plan_for(m, [o], (900, 600))
    assert r.found and r.shape == "retract" and len(r.path) == 4
    assert r.path[1][1] == r.path[2][1] == 550         # retracted until it just touches o


def test_straight_line_blocked_names_the_obstacle():
    m = mod("m", (100, 600))
    o = mod("o", (500, 650), cable=Edge.NORTH)
    r = plan_for(m, [o], (900, 600), straight_line=True)
    assert r.status is PlanStatus.STRAIGHT_BLOCKED and r.reason == "straight line blocked by o"


def test_destination_outside_and_occupied():
    m = mod("m", (100, 300))
    o = mod("o", (600, 300))
    assert plan_for(m, [o], (990, 300)).status is PlanStatus.OUTSIDE
    r = plan_for(m, [o], (620, 320))
    assert r.status is PlanStatus.OCCUPIED and r.reason == "destination occupied by o"


def test_all_four_cable_edges_plan_the_same_mirrored_problem():
    ws = Workspace(800, 800)
    for edge, start, goal, ob_at in [
        (Edge.SOUTH, (100, 500), (700, 500), (400, 550)),
        (Edge.NORTH, (700, 300), (100, 300), (400, 250)),
        (Edge.EAST, (300, 100), (300, 700), (250, 400)),
        (Edge.WEST, (500, 700), (500, 100), (550, 400)),
    ]:
        opposite = {Edge.SOUTH: Edge.NORTH, Edge.NORTH: Edge.SOUTH, Edge.EAST: Edge.WEST, Edge.WEST: Edge.EAST}[edge]
        m = Module("m", (100, 100), edge, start)
        o = Module("o", (100, 100), opposite, ob_at)
        r = plan(view(ws, m, [Obstacle(o, Stand(o.at))]), start, goal, PROFILE)
        assert r.found and r.shape == "retract", edge


# --- the lowest path (the displacement search's, §3.3.1 step 3) ---------------------

@settings(max_examples=200, deadline=None)
@given(scene(), st.data())
def test_the_lowest_path_is_free_whenever_a_path_is_and_sweeps_within_it(sc, data):
    """lowest() retracts to the cable edge, crosses and extends. Judged by
    shapely, not by the contour: it is free wherever plan() finds a path, it
    is reasonable and of at most three segments, and what it sweeps lies
    inside what plan()'s path sweeps (so it can only hit fewer modules)."""
    from tether.model.planner import lowest
    ws, m, obstacles = sc
    v = view(ws, m, obstacles)
    regions = [obstacle_region(ob, ws) for ob in obstacles]
    if overlap_area(shadow_poly(m, ws, m.at), regions) != 0.0:
        return
    goal = data.draw(placed_point(m, ws))
    found = plan(v, m.at, goal, PROFILE)
    low = lowest(v, m.at, goal, PROFILE)
    if not found.found:
        assert not low.found or low.path == (m.at,)
        return
    assert low.found, (found.path, low.reason)
    path = low.path
    assert path[0] == m.at and path[-1] == goal and 1 <= len(path) <= 4
    assert all(p[0] == q[0] or p[1] == q[1] for p, q in zip(path, path[1:])) or len(path) == 2
    assert path_area(m, ws, path, regions) <= CLEAR
    xs = [v.centre(p)[0] for p in path]
    assert xs == sorted(xs) or xs == sorted(xs, reverse=True)
    if len(found.path) > 1 and len(path) > 1:
        mine = shapely_union(m, ws, path)
        theirs = shapely_union(m, ws, found.path)
        assert mine.difference(theirs).area <= 1e-6 * max(1.0, mine.area), (path, found.path)


def shapely_union(m, ws, path):
    import shapely
    return shapely.union_all([swept_region(m, ws, p, q) for p, q in zip(path, path[1:])])


def test_the_lowest_path_passes_under_what_the_fastest_crosses():
    """A south-cable module going east past a north-cable module hanging
    down to y = 200: plan() retracts just enough (to y = 150, touching it),
    lowest() all the way to its cable edge, and is free too."""
    from tether.model.planner import lowest
    ws = Workspace(1000, 600, 0.0)
    m = Module("m", (100, 100), Edge.SOUTH, (150, 400))
    o = Module("o", (100, 100), Edge.NORTH, (500, 250))   # its shadow: x 450..550, y 200..600
    v = view(ws, m, [Obstacle(o, Stand(o.at))])
    low = lowest(v, m.at, (850, 400), PROFILE)
    assert low.found
    assert low.path == ((150, 400), (150, 50.0), (850, 50.0), (850, 400))
    assert v.hits(low.path) == ()
    assert plan(v, m.at, (850, 400), PROFILE).path == ((150, 400), (150, 150.0), (850, 150.0), (850, 400))
