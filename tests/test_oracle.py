"""The displacement oracle (tether.verify.oracle) and its instance generator (issue 15).

Hand-built worlds with a known answer (the paper's Figure 1 chain of
displacements, impossible requests, one of each class), then properties
checked with geometry written here from docs/design.md §1 alone (shapely
boxes and hulls, nothing from the oracle or the model): every solution the
oracle returns is valid move by move; "static" is exactly "some path of the
family is free" (lemma 1 of the oracle); no single displacement to any
place of a plain x-y grid beats the oracle's class (lemma 2, and its
places); the generator is deterministic and its requests are blocked.
"""

from __future__ import annotations

import ast
import json
import pathlib
import random

import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tether.verify import instances as gen
from tether.verify import oracle

AREA = 1e-6   # mm²: positive-area overlap, as the brief counts it
EDGES = ("south", "north", "east", "west")


# --- worlds by hand ------------------------------------------------------------

def mod(mid, cable, at, size=(100.0, 100.0), tool=(0.0, 0.0), **extra):
    d = {"id": mid, "size": list(size), "cable": cable, "at": list(at), "tool": list(tool)}
    d.update(extra)
    return d


def world(mods, module, to, width=1000.0, height=600.0, process="p1"):
    return {"workspace": {"width": width, "height": height, "clearance": 2.0}, "modules": mods,
            "profile": [[2000.0, 400.0]], "requests": [{"process": process, "module": module, "to": list(to)}]}


# --- independent geometry (docs/design.md §1) -----------------------------------

def _space(ws):
    return shapely.box(0.0, 0.0, ws["width"], ws["height"])


def _unclipped(ws, m, p):
    w, h = m["size"]
    tx, ty = m.get("tool", (0.0, 0.0))
    c = ws.get("clearance", 0.0)
    cx, cy = p[0] - tx, p[1] - ty
    x0, y0, x1, y1 = cx - w / 2 - c, cy - h / 2 - c, cx + w / 2 + c, cy + h / 2 + c
    if m["cable"] == "south":
        y0 = min(y0, 0.0)
    elif m["cable"] == "north":
        y1 = max(y1, ws["height"])
    elif m["cable"] == "west":
        x0 = min(x0, 0.0)
    else:
        x1 = max(x1, ws["width"])
    return shapely.box(x0, y0, x1, y1)


def _shadow(ws, m, p):
    return _unclipped(ws, m, p).intersection(_space(ws))


def _sweep(ws, m, p, q):
    return shapely.union(_unclipped(ws, m, p), _unclipped(ws, m, q)).convex_hull.intersection(_space(ws))


def _region(ws, m, path):
    if len(path) == 1:
        return _shadow(ws, m, path[0])
    return shapely.union_all([_sweep(ws, m, p, q) for p, q in zip(path, path[1:])])


def _fits(ws, m, p):
    w, h = m["size"]
    tx, ty = m.get("tool", (0.0, 0.0))
    cx, cy = p[0] - tx, p[1] - ty
    e = 1e-6
    return w / 2 - e <= cx <= ws["width"] - w / 2 + e and h / 2 - e <= cy <= ws["height"] - h / 2 + e


def _along(m):
    return 0 if m["cable"] in ("south", "north") else 1


def _reasonable(m, path):
    k = _along(m)
    us = [p[k] for p in path]
    return us == sorted(us) or us == sorted(us, reverse=True)


def _hits(region, others):
    return [mid for mid, geo in others if region.intersection(geo).area > AREA]


def _others(doc, pos, mover):
    """Every module but mover as it is at that moment: a shadow, or a busy one's whole sweep."""
    ws, out = doc["workspace"], []
    for m in doc["modules"]:
        if m["id"] == mover:
            continue
        if m.get("path"):
            out.append((m["id"], _region(ws, m, [tuple(p) for p in m["path"]])))
        else:
            out.append((m["id"], _shadow(ws, m, pos[m["id"]])))
    return out


def _move_problem(doc, m, path, pos):
    """Why this move is not valid now, or None."""
    ws = doc["workspace"]
    if len(path) > 4:
        return f"{m['id']}: {len(path) - 1} segments"
    if not _reasonable(m, path):
        return f"{m['id']}: not monotone along its cable edge"
    if any(abs(a - b) > 1e-9 for a, b in zip(path[0], pos[m["id"]])):
        return f"{m['id']}: path starts at {path[0]}, not where it is {pos[m['id']]}"
    if not all(_fits(ws, m, p) for p in path):
        return f"{m['id']}: leaves the workspace"
    hit = _hits(_region(ws, m, path), _others(doc, pos, m["id"]))
    return f"{m['id']}: sweeps into {hit}" if hit else None


def check_solution(doc, answer, req=None):
    """Replay the oracle's moves, one at a time, everybody else at rest."""
    req = req or doc["requests"][0]
    mods = {m["id"]: m for m in doc["modules"]}
    pos = {m["id"]: tuple(m["at"]) for m in doc["modules"]}
    moves = [(mid, [tuple(p) for p in path]) for mid, path in answer.moves]
    assert len(moves) == {"static": 1, "one": 2, "two": 3, "cascade": 3}[answer.kind]
    assert moves[-1][0] == req["module"]
    assert abs(moves[-1][1][-1][0] - req["to"][0]) <= 1e-9 and abs(moves[-1][1][-1][1] - req["to"][1]) <= 1e-9
    movers = [mid for mid, _ in moves[:-1]]
    assert len(set(movers)) == len(movers) and req["module"] not in movers
    for mid in movers:
        m = mods[mid]
        assert not m.get("path") and m.get("owner") in (None, req.get("process")), f"{mid} may not be displaced"
    for mid, path in moves:
        problem = _move_problem(doc, mods[mid], path, pos)
        assert problem is None, problem
        pos[mid] = path[-1]
    if answer.kind == "two":   # the other order works too (with the full retraction if need be)
        pos = {m["id"]: tuple(m["at"]) for m in doc["modules"]}
        for mid, path in (moves[1], moves[0]):
            options = [path, _lowest_path(doc["workspace"], mods[mid], pos[mid], path[-1])]
            assert any(_move_problem(doc, mods[mid], p, pos) is None for p in options), f"{mid} first fails"
            pos[mid] = path[-1]


def _lowest(ws, m):
    w, h = m["size"]
    tx, ty = m.get("tool", (0.0, 0.0))
    return {"south": h / 2 + ty, "north": ws["height"] - h / 2 + ty,
            "west": w / 2 + tx, "east": ws["width"] - w / 2 + tx}[m["cable"]]


def _pt(m, u, v):
    return (u, v) if _along(m) == 0 else (v, u)


def _uv(m, p):
    return (p[0], p[1]) if _along(m) == 0 else (p[1], p[0])


def _lowest_path(ws, m, s, g):
    low = _lowest(ws, m)
    (su, _), (gu, _) = _uv(m, s), _uv(m, g)
    return [s, _pt(m, su, low), _pt(m, gu, low), g]


def _family(ws, m, s, g, step=7.0):
    """Straight, both Ls, retract-across-extend at levels every step mm (written here, not the oracle's)."""
    (su, sv), (gu, gv) = _uv(m, s), _uv(m, g)
    low = _lowest(ws, m)
    out = [[s, g], [s, _pt(m, gu, sv), g], [s, _pt(m, su, gv), g]]
    near = min(sv, gv) if m["cable"] in ("south", "west") else max(sv, gv)
    n = int(abs(near - low) / step)
    for i in range(n + 2):
        r = near + (low - near) * min(1.0, i / (n + 1))
        out.append([s, _pt(m, su, r), _pt(m, gu, r), g])
    return out


def _free_somehow(doc, mid, s, g, pos):
    m = next(x for x in doc["modules"] if x["id"] == mid)
    return any(_move_problem(doc, m, _dedup(p), pos) is None for p in _family(doc["workspace"], m, s, g))


def _dedup(path):
    out = [path[0]]
    for p in path[1:]:
        if abs(p[0] - out[-1][0]) > 1e-9 or abs(p[1] - out[-1][1]) > 1e-9:
            out.append(p)
    return out


def solved(doc, kind, detail=None):
    answer = oracle.solve(doc)
    assert answer.kind == kind, (answer.kind, answer.reason)
    if detail is not None:
        assert answer.detail == detail
    if kind is not None:
        check_solution(doc, answer)
    return answer


# --- (a) the paper's Figure 1: a chain of displacements -------------------------

# Module 1 (south cable) is asked into the north-west corner; its goal's shadow
# reaches up into the north row, where module 2 stands over it. 2 cannot go
# west (the wall), so it must slide east, where 3 stands; 3 east, where 4
# stands; 4 east, where 5 stands. Figure 1's request moves 5 modules; within
# three moves only the chains of two and three modules are served.
FIGURE_1 = [mod("m1", "south", (300.0, 60.0)), mod("m2", "north", (110.0, 550.0)),
            mod("m3", "north", (230.0, 550.0)), mod("m4", "north", (340.0, 550.0)),
            mod("m5", "north", (450.0, 550.0))]
GOAL_1 = (110.0, 470.0)


def test_figure_1_chain_alone_is_static():
    solved(world(FIGURE_1[:1], "m1", GOAL_1), "static")


def test_figure_1_module_2_in_the_way_is_one_displacement():
    a = solved(world(FIGURE_1[:2], "m1", GOAL_1), "one")
    assert a.blockers == ("m2",) and [m for m, _ in a.moves] == ["m2", "m1"]


def test_figure_1_module_3_behind_module_2_is_a_cascade():
    a = solved(world(FIGURE_1[:3], "m1", GOAL_1), "cascade", "helper")
    assert a.blockers == ("m2",) and [m for m, _ in a.moves] == ["m3", "m2", "m1"]


@pytest.mark.parametrize("n", [4, 5])
def test_figure_1_longer_chains_need_more_than_three_moves(n):
    a = solved(world(FIGURE_1[:n], "m1", GOAL_1), None)
    assert a.blockers == ("m2",)


def test_figure_1_chain_served_once_the_row_has_room():
    # Module 3 with room beyond it: module 4 far enough east that 3 fits between.
    mods = FIGURE_1[:3] + [mod("m4", "north", (460.0, 550.0))]
    solved(world(mods, "m1", GOAL_1), "cascade", "helper")


def test_figure_1_chain_in_a_tight_row_needs_an_exact_place():
    # m4 stands so that m3 has a window of 0.3 mm (318 to 318.3), off any
    # grid: only the contact positions find it.
    mods = FIGURE_1[:3] + [mod("m4", "north", (422.3, 550.0))]
    a = solved(world(mods, "m1", GOAL_1), "cascade", "helper")
    assert 318.0 - 1e-9 <= a.moves[0][1][-1][0] <= 318.3 + 1e-9


# --- (b) impossible requests -----------------------------------------------------

def test_goal_occupied_by_a_module_owned_by_another_process():
    mods = [mod("m1", "south", (100.0, 60.0)), mod("m2", "north", (500.0, 400.0), owner="p2")]
    a = solved(world(mods, "m1", (500.0, 300.0)), None)
    assert "not displaceable" in a.reason and a.blockers == ("m2",)


def test_the_same_module_owned_by_the_requesting_process_may_be_displaced():
    mods = [mod("m1", "south", (100.0, 60.0)), mod("m2", "north", (500.0, 400.0), owner="p1")]
    solved(world(mods, "m1", (500.0, 300.0)), "one")


def test_workspace_split_by_an_owned_module_on_the_same_edge():
    mods = [mod("m1", "south", (100.0, 60.0)), mod("m2", "south", (500.0, 60.0), owner="p2")]
    solved(world(mods, "m1", (800.0, 60.0)), None)


def test_workspace_split_by_a_busy_module():
    # m2 is on its way north across the south edge between m1 and its goal.
    mods = [mod("m1", "south", (100.0, 60.0)),
            mod("m2", "south", (500.0, 60.0), path=[[500.0, 60.0], [500.0, 300.0]])]
    a = solved(world(mods, "m1", (800.0, 300.0)), None)
    assert a.blockers == ("m2",)


def test_a_busy_module_sweeping_diagonally_clear_of_the_way_is_no_obstacle():
    mods = [mod("m1", "south", (100.0, 60.0)),
            mod("m2", "north", (300.0, 540.0), path=[[300.0, 540.0], [700.0, 450.0]])]
    solved(world(mods, "m1", (800.0, 200.0)), "static")


def test_a_busy_module_sweeping_diagonally_into_the_goal_blocks_it():
    mods = [mod("m1", "south", (100.0, 60.0)),
            mod("m2", "north", (300.0, 540.0), path=[[300.0, 540.0], [700.0, 300.0]])]
    solved(world(mods, "m1", (800.0, 200.0)), None)


def test_a_busy_module_in_the_escape_of_a_blocker():
    # Module 2 must slide east along the north row; module 3 is busy sweeping it.
    busy = mod("m3", "north", (400.0, 550.0), path=[[400.0, 550.0], [300.0, 550.0]])
    solved(world(FIGURE_1[:2] + [busy], "m1", GOAL_1), None)
    resting = mod("m3", "north", (400.0, 550.0))
    solved(world(FIGURE_1[:2] + [resting], "m1", GOAL_1), "one")


def test_a_diagonal_sweep_is_the_hull_of_unclipped_shadows():
    # m1 starts against the west wall (its clearance pokes past it). The hull
    # of the clipped shadows passes just under m2's shadow's corner; the
    # shadows on the way (the hull of the unclipped ones) reach into it by
    # about 1 mm², so the straight line is not free, though a path is.
    ws = {"width": 1000.0, "height": 600.0, "clearance": 2.0}
    r = mod("m1", "south", (50.0, 60.0))
    b = 112.0 + (452.0 - 112.0) / 548.0 * 82.0 + 0.02      # above the clipped hull at x = 82
    other = mod("m2", "west", (40.0, b + 2.0 + 40.0), size=(80.0, 80.0))
    doc = world([r, other], "m1", (600.0, 400.0))
    assert _shadow(ws, other, other["at"]).bounds[1] == pytest.approx(b)
    assert _sweep(ws, r, (50.0, 60.0), (600.0, 400.0)).intersection(_shadow(ws, other, other["at"])).area > 0.1
    a = solved(doc, "static")
    assert len(a.moves[0][1]) > 2


@pytest.mark.parametrize("to", [(20.0, 300.0), (500.0, 580.0), (1200.0, 60.0), (500.0, -10.0)])
def test_a_goal_where_the_footprint_does_not_fit(to):
    a = solved(world([mod("m1", "south", (100.0, 60.0))], "m1", to), None)
    assert "outside" in a.reason


def test_a_busy_requester_is_not_served():
    mods = [mod("m1", "south", (100.0, 60.0), path=[[100.0, 60.0], [100.0, 200.0]])]
    solved(world(mods, "m1", (500.0, 60.0)), None)


def test_three_modules_in_the_way_are_beyond_three_moves():
    mods = [mod("m1", "south", (100.0, 60.0))] + [mod(f"m{i}", "north", (200.0 + 130 * i, 140.0))
                                                 for i in range(2, 5)]
    a = solved(world(mods, "m1", (900.0, 60.0)), None)
    assert len(a.blockers) == 3


# --- (c) one of each class ------------------------------------------------------

def test_one_a_north_module_hanging_into_the_way_retracts():
    mods = [mod("m1", "south", (100.0, 60.0)), mod("m2", "north", (300.0, 140.0))]
    a = solved(world(mods, "m1", (600.0, 60.0)), "one")
    assert a.moves[0][1][-1] == (300.0, 550.0)   # straight up to its edge


def test_two_independent_blockers_retract_in_either_order():
    mods = [mod("m1", "south", (100.0, 60.0)), mod("m2", "north", (300.0, 140.0)),
            mod("m3", "north", (480.0, 130.0))]
    a = solved(world(mods, "m1", (700.0, 60.0)), "two")
    assert a.blockers == ("m2", "m3")


def test_two_modules_on_the_same_edge_go_in_order_a_cascade():
    # Both must pass m1's goal eastward; the nearer one cannot pass the farther one.
    mods = [mod("m1", "south", (100.0, 60.0)), mod("m2", "south", (250.0, 60.0)),
            mod("m3", "south", (380.0, 60.0))]
    a = solved(world(mods, "m1", (500.0, 60.0)), "cascade", "ordered")
    assert [m for m, _ in a.moves] == ["m3", "m2", "m1"]


def test_a_perpendicular_helper_makes_a_cascade():
    # m2 (north) over m1's goal must slide west (m4 east of it is owned by
    # another process); the west-cable m3 lies across the north row's west
    # part, in m2's way but not in m1's, and clears by retracting west.
    mods = [mod("m1", "south", (800.0, 60.0)), mod("m2", "north", (500.0, 550.0)),
            mod("m4", "north", (604.0, 550.0), owner="p2"), mod("m3", "west", (330.0, 550.0))]
    a = solved(world(mods, "m1", (500.0, 450.0)), "cascade", "helper")
    assert a.blockers == ("m2",) and [m for m, _ in a.moves] == ["m3", "m2", "m1"]


def test_the_oracle_imports_nothing_from_the_model_or_the_runtime():
    tree = ast.parse(pathlib.Path(oracle.__file__).read_text())
    names = [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
    names += [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
    assert all(not x.startswith("tether") for x in names), names
    assert set(x.split(".")[0] for x in names) <= {"__future__", "math", "dataclasses", "shapely", "numpy"}


# --- (d) properties over random worlds --------------------------------------------

reals = st.floats(0.0, 1.0, allow_nan=False, allow_infinity=False)


@st.composite
def worlds(draw):
    """A world built module by module (a place that does not fit is skipped,
    never filtered), now and then with an owned or a busy module, and one request."""
    ws = {"width": draw(st.floats(600.0, 900.0)), "height": draw(st.floats(450.0, 700.0)), "clearance": 2.0}
    mods = []
    for i in range(draw(st.integers(4, 7))):
        cable = draw(st.sampled_from(EDGES))
        size = (draw(st.floats(80.0, 160.0)), draw(st.floats(80.0, 160.0)))
        tool = ((draw(reals) - 0.5) * 0.6 * size[0], (draw(reals) - 0.5) * 0.6 * size[1])
        m = {"id": f"m{i + 1}", "size": list(size), "cable": cable, "tool": list(tool)}
        depth = draw(st.one_of(st.just(0.0), reals.map(lambda f: f * 0.6)))
        m["at"] = list(_place(ws, m, draw(reals), depth))
        shadow = _shadow(ws, m, m["at"])
        if any(shadow.intersection(_shadow(ws, o, o["at"])).area > AREA for o in mods):
            continue
        mods.append(m)
    doc = {"workspace": ws, "modules": mods, "profile": [[2000.0, 400.0]]}
    extra = draw(st.sampled_from(["none", "none", "owned", "busy"]))
    if extra == "owned" and len(mods) > 1:
        mods[draw(st.integers(1, len(mods) - 1))]["owner"] = "p2"
    if extra == "busy" and len(mods) > 1:
        k = draw(st.integers(1, len(mods) - 1))
        m = mods[k]
        to = _place(ws, m, draw(reals), draw(reals) * 0.6)
        swept = _sweep(ws, m, m["at"], to)
        if not _hits(swept, [(o["id"], _shadow(ws, o, o["at"])) for o in mods if o is not m]):
            m["path"] = [list(m["at"]), list(to)]
    r = mods[0]
    doc["requests"] = [{"process": "p1", "module": r["id"], "to": list(_place(ws, r, draw(reals), draw(reals) * 0.8)),
                        "id": "r1"}]
    return doc


def _place(ws, m, f_along, f_depth):
    """The point of interest for a footprint f_along of the way along the cable
    edge, its near side f_depth of the free depth away from the edge."""
    w, h = m["size"]
    length, depth = (ws["width"], ws["height"]) if _along(m) == 0 else (ws["height"], ws["width"])
    a, b = (w, h) if _along(m) == 0 else (h, w)
    u = a / 2 + f_along * (length - a)
    d = f_depth * max(0.0, depth - b)
    v = {"south": d + b / 2, "west": d + b / 2, "north": depth - d - b / 2, "east": depth - d - b / 2}[m["cable"]]
    cx, cy = _pt(m, u, v)
    return (cx + m["tool"][0], cy + m["tool"][1])


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds())
def test_every_solution_the_oracle_returns_is_valid_move_by_move(doc):
    answer = oracle.solve(doc)
    if answer.kind is not None:
        check_solution(doc, answer)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds())
def test_static_exactly_when_some_path_of_the_family_is_free(doc):
    """Lemma 1: if any straight, L or retraction path is free, the oracle's P* is."""
    req = doc["requests"][0]
    r = doc["modules"][0]
    pos = {m["id"]: tuple(m["at"]) for m in doc["modules"]}
    free = r.get("owner") is None and not r.get("path") and _fits(doc["workspace"], r, req["to"]) \
        and _free_somehow(doc, r["id"], tuple(r["at"]), tuple(req["to"]), pos)
    assert (oracle.solve(doc).kind == "static") == free


def _box(ws, m, p):
    return _shadow(ws, m, p).bounds


def _boxes_clear(path, ws, m, others):
    """An axis-aligned path's sweep (the bounding boxes of its segments' end
    shadows) against boxes, by arithmetic: the fast form of _move_problem's
    sweep check for the grid search below."""
    for p, q in zip(path, path[1:]) if len(path) > 1 else [(path[0], path[0])]:
        a, b = _box(ws, m, p), _box(ws, m, q)
        seg = (min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]))
        for o in others:
            dx, dy = min(seg[2], o[2]) - max(seg[0], o[0]), min(seg[3], o[3]) - max(seg[1], o[1])
            if dx > 0 and dy > 0 and dx * dy > AREA:
                return False
    return True


def _one_displacement_on_a_grid(doc, step=20.0):
    """Some displaceable module parked anywhere on an x-y grid (its full
    retraction path to get there, the requester's full retraction after)."""
    ws, req = doc["workspace"], doc["requests"][0]
    if any(m.get("path") for m in doc["modules"]):
        return None   # the boxes below are shadows at rest only
    r = next(m for m in doc["modules"] if m["id"] == req["module"])
    pos = {m["id"]: tuple(m["at"]) for m in doc["modules"]}
    for a in doc["modules"]:
        if a is r or a.get("owner") not in (None, req["process"]):
            continue
        rest = [_box(ws, o, pos[o["id"]]) for o in doc["modules"] if o is not a]
        others_r = [_box(ws, o, pos[o["id"]]) for o in doc["modules"] if o is not a and o is not r]
        r_path = _dedup(_lowest_path(ws, r, pos[r["id"]], tuple(req["to"])))
        w, h = a["size"]
        nx, ny = int((ws["width"] - w) / step), int((ws["height"] - h) / step)
        for i in range(nx + 1):
            for j in range(ny + 1):
                p = (w / 2 + i * step + a["tool"][0], h / 2 + j * step + a["tool"][1])
                if not _boxes_clear(_dedup(_lowest_path(ws, a, pos[a["id"]], p)), ws, a, rest):
                    continue
                if _boxes_clear(r_path, ws, r, others_r + [_box(ws, a, p)]):
                    return (a["id"], p)
    return None


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds())
def test_no_single_displacement_on_a_plain_grid_beats_the_oracle(doc):
    """Lemma 2 and the oracle's places: a displaced module parked anywhere
    (not only fully retracted, not only at the oracle's positions) that
    serves the request means the oracle finds one displacement or none needed."""
    answer = oracle.solve(doc)
    if answer.kind in ("static", "one") or "outside" in answer.reason or answer.reason.endswith("is busy") \
            or "owned by" in answer.reason:
        return
    assert _one_displacement_on_a_grid(doc) is None, answer


def test_the_oracle_never_finds_less_than_a_grid_search_on_biased_worlds():
    """The same comparison on worlds the generator builds (more blocked requests)."""
    rng = random.Random(5)
    checked = 0
    for _ in range(40):
        doc = gen.biased_world(rng)
        if len(doc["modules"]) < 4:
            continue
        doc["requests"] = [gen.random_request(rng, doc)]
        answer = oracle.solve(doc)
        if answer.kind not in ("static", "one"):
            assert _one_displacement_on_a_grid(doc, step=25.0) is None, doc
            checked += 1
    assert checked >= 10


# --- (e) the generator -------------------------------------------------------------

def test_the_generator_is_deterministic_and_its_requests_are_blocked():
    first, counts = gen.instances(11, 4, unsolved=2)
    again, counts_again = gen.instances(11, 4, unsolved=2)
    assert json.dumps(first, sort_keys=True) == json.dumps(again, sort_keys=True) and counts == counts_again
    assert json.dumps(first) != json.dumps(gen.instances(12, 4)[0])
    for kind in gen.CLASSES:
        assert len(first[kind]) == 4
        for doc in first[kind]:
            answer = oracle.solve(doc)
            assert answer.kind == kind and answer.blockers
            check_solution(doc, answer)
            req, r = doc["requests"][0], next(m for m in doc["modules"] if m["id"] == doc["requests"][0]["module"])
            pos = {m["id"]: tuple(m["at"]) for m in doc["modules"]}
            assert not _free_somehow(doc, r["id"], tuple(r["at"]), tuple(req["to"]), pos)
    assert len(first["unsolved"]) == 2 and all(oracle.solve(d).kind is None for d in first["unsolved"])


def test_generated_instances_are_scenarios_tether_reads():
    from tether.model.scenario import load_scenario
    found, _ = gen.instances(3, 2)
    for kind in gen.CLASSES:
        for doc in found[kind]:
            sc = load_scenario(json.loads(json.dumps(doc)))
            assert len(sc.modules) >= 4 and len(sc.requests) == 1
            assert any(m.at[0] != int(m.at[0]) for m in sc.modules)   # real coordinates


def test_the_command_line_writes_one_scenario_a_line(capsys):
    assert gen.main(["--seed", "2", "--per-class", "2"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 6
    assert [json.loads(x)["name"].split("-")[0] for x in lines] == ["one"] * 2 + ["two"] * 2 + ["cascade"] * 2
