"""The z3 lemmas (proofs/) are about the code: same formulas, same inputs.

Each lemma restates a formula of the model over a backend; here the same
functions run on floats and must agree with the model's, so a change to the
code that breaks a lemma's premise fails a test. The last test runs the
whole proof suite (proofs/run.py) and expects every lemma proved and every
wrong twin refuted.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from proofs import cspace, envelope, kinematics, retraction, start_safety, sweep, three_segment  # noqa: E402
from proofs import frames as pframes  # noqa: E402
from proofs.common import PY  # noqa: E402
from tests.strategies import modules, workspaces  # noqa: E402
from tether.model import frames as mframes  # noqa: E402
from tether.model.contour import (Contour, flat_envelope, from_pieces, merge, notch,  # noqa: E402
                                  sweep_pieces)
from tether.model.cspace import Obstacle, Stand, view, virtual_box  # noqa: E402
from tether.model.kinematics import Profile  # noqa: E402
from tether.model.planner import plan  # noqa: E402
from tether.model.tolerance import LENGTH  # noqa: E402
from tether.model.world import Edge, Module, Workspace  # noqa: E402

coord = st.integers(-50, 50).map(float) | st.floats(-1e3, 1e3, allow_nan=False)
small = st.integers(0, 40).map(float)


def close(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-9)


# --- lemma 1: C-space reduction -------------------------------------------------

@given(coord, coord, coord, coord, small, small)
def test_notch_is_the_lemmas_formula(a, b, c, d, hw, hh):
    assert notch((a, b, c, d), hw, hh) == cspace.notch_formula((a, b, c, d), hw, hh)


@settings(max_examples=200, deadline=None)
@given(st.data())
def test_view_boxes_are_the_lemmas_boxes(data):
    """hw, hh as the lemma has them; the notch is built from the obstacle's unclipped
    virtual box, and that box clipped to the workspace is the world's shadow (§1)."""
    ws = data.draw(workspaces())
    m = data.draw(modules(ws, "m"))
    ob = data.draw(modules(ws, "o"))
    v = view(ws, m, [Obstacle(ob, Stand(ob.at))])
    w, h = v.frame.size_to_virtual(m.size)
    assert (v.hw, v.hh) == cspace.half_extents(w, h, ws.clearance)
    box = virtual_box(v.frame, ws, ob, ob.at)
    a, b, c, d = box
    clipped = cspace.clip((a, c, b, d), v.frame.width, v.frame.height)
    r = v.frame.rect_to_virtual(ob.shadow(ws))
    assert all(close(p, q) for p, q in zip(clipped, (r.x0, r.y0, r.x1, r.y1)))
    # The premises of cspace.reduction_clipped hold: the box meets the workspace, m is reachable.
    assert a < b and c < d and a < v.frame.width and b > 0 and c < v.frame.height and d > 0
    cx, cy = v.centre(m.at)
    assert v.reachable((cx, cy))
    # And the reduction itself, on these floats: notch test == shadows overlap.
    lo, hi, val = cspace.notch_formula(box, v.hw, v.hh)
    mine = v.frame.rect_to_virtual(m.shadow(ws))
    overlap = mine.overlaps(r)
    if min(abs(cx - lo), abs(cx - hi), abs(cy - val)) > 1e-6:
        assert overlap == (lo < cx < hi and cy > val)


@settings(max_examples=200, deadline=None)
@given(st.data())
def test_view_notches_are_the_tolerant_lemmas(data):
    """cspace.reduction_tolerant is about the code: a standing obstacle's part
    of the view is tolerant_notch of its virtual box, and the view's point
    test is in_tolerant_notch with L = tolerance.LENGTH."""
    ws = data.draw(workspaces())
    m = data.draw(modules(ws, "m"))
    ob = data.draw(modules(ws, "o"))
    v = view(ws, m, [Obstacle(ob, Stand(ob.at))])
    box = virtual_box(v.frame, ws, ob, ob.at)
    lo, hi, val = cspace.tolerant_notch(box, v.hw, v.hh, LENGTH)
    (mid, ((piece,),)), = v.parts
    assert mid == "o" and piece == (lo, hi, val, val)
    cx, cy = v.centre(m.at)
    assert v.point_free(m.at) == (not cspace.in_tolerant_notch(cx, cy, (lo, hi, val), LENGTH))


# --- lemma 2: frames ------------------------------------------------------------

def test_proof_reads_the_codes_matrices():
    assert pframes.MATRIX is mframes._MATRIX
    assert pframes.EDGE_IN_FRAME is mframes._EDGE_IN_FRAME


@given(st.sampled_from(list(Edge)), st.integers(1, 3000), st.integers(1, 3000), coord, coord)
def test_frame_offsets_are_the_lemmas_rule(edge, w, h, x, y):
    ws = Workspace(float(w), float(h))
    f = mframes.Frame.of(edge, ws)
    want = pframes.frame_formula(pframes.MATRIX[edge], float(w), float(h))
    assert (f.a, f.b, f.c, f.d, f.tu, f.tv, f.width, f.height) == want
    assert f.to_virtual((x, y)) == pframes.to_virtual(want, (x, y))
    assert f.to_world((x, y)) == pframes.to_world(want, (x, y))
    assert f.size_to_virtual((x, y)) == pframes.size_to_virtual(want, (x, y))


# --- lemma 3: envelope and merge -------------------------------------------------

notch_st = st.tuples(st.integers(-5, 25), st.integers(1, 12), st.integers(-5, 30)).map(
    lambda t: (float(t[0]), float(t[0] + t[1]), float(t[2])))


@given(st.lists(notch_st, max_size=6), st.integers(0, 40).map(lambda k: k / 2.0))
def test_flat_envelope_value_is_the_lemmas(notches, x):
    ceiling = 20.0
    c = flat_envelope(0.0, 20.0, ceiling, [(a, b, v, f"n{i}") for i, (a, b, v) in enumerate(notches)])
    assert c.value_at(x) == envelope.envelope_value(notches, ceiling, x)


def _one_piece(x0, x1, y0, y1, s):
    return Contour((x0, x1), (y0, y1), (y0,), (y1,), (s,))


@given(st.integers(-20, 20), st.integers(1, 30), *[st.integers(-20, 20)] * 4, st.integers(1, 99))
def test_merge_step_is_the_lemmas(x0, w, fu, fv, gu, gv, k):
    x0, x1 = float(x0), float(x0 + w)
    m = merge(_one_piece(x0, x1, float(fu), float(fv), "f"), _one_piece(x0, x1, float(gu), float(gv), "g"))
    p = x0 + (x1 - x0) * k / 100.0
    got = m.value_at(p)
    assert close(got, envelope.merged_value(x0, x1, float(fu), float(fv), float(gu), float(gv), p))
    s = k / 100.0
    assert close(got, min(fu + s * (fv - fu), gu + s * (gv - gu)))


# --- lemma 4: retraction ----------------------------------------------------------

@given(st.lists(notch_st, max_size=6), st.integers(0, 40).map(lambda k: k / 2.0), coord, coord)
def test_vertical_segment_test_is_the_lemmas(notches, x, py, qy):
    c = flat_envelope(0.0, 20.0, 20.0, [(a, b, v, f"n{i}") for i, (a, b, v) in enumerate(notches)])
    assert c.segment_free((x, py), (x, qy)) == retraction.vertical_free(py, qy, c.value_at(x), PY, LENGTH)


# --- lemma 5: swept contour ---------------------------------------------------------

box_st = st.tuples(coord, st.floats(0.5, 100), coord, st.floats(0.5, 100)).map(
    lambda t: (t[0], t[0] + t[1], t[2], t[2] + t[3]))


@given(box_st, box_st, small, small)
def test_sweep_pieces_are_the_lemmas(box0, box1, hw, hh):
    assert sweep_pieces(box0, box1, hw, hh) == sweep.sweep_pieces_formula(box0, box1, hw, hh)


@given(box_st, box_st, small, small, st.floats(0, 1))
def test_swept_contour_value_is_the_lemmas(box0, box1, hw, hh, s):
    pieces = sweep_pieces(box0, box1, hw, hh)
    lo = min(p[0] for p in pieces) - 10.0
    hi = max(p[1] for p in pieces) + 10.0
    ceiling = 1e6
    c = from_pieces(lo, hi, ceiling, pieces, "o")
    terms = sweep.sweep_terms(box0, box1, hw, hh)
    xs = [min(lo + s * (hi - lo), hi)] + [p[0] for p in pieces] + [p[1] for p in pieces]
    for x in xs:
        covered, g = sweep.sweep_value(terms, x)
        want = g if covered else ceiling
        assert math.isclose(c.value_at(x), want, rel_tol=1e-9, abs_tol=1e-6)


# --- lemma 6: three segments -----------------------------------------------------------

@st.composite
def contours(draw):
    notches = draw(st.lists(notch_st, max_size=5))
    c = flat_envelope(0.0, 20.0, 20.0, [(a, b, v, f"n{i}") for i, (a, b, v) in enumerate(notches)])
    if draw(st.booleans()):
        b0, b1 = draw(box_st), draw(box_st)
        c = merge(c, from_pieces(0.0, 20.0, 20.0, sweep_pieces(b0, b1, 0.0, 0.0), "s"))
    return c


@given(contours(), st.integers(0, 40), st.integers(0, 40))
def test_contour_minimum_is_the_lemmas(c, i, j):
    x0, x1 = sorted((i / 2.0, j / 2.0))
    got = c.minimum(x0, x1)
    want = three_segment.minimum(c.xs, c.pv, c.yl, c.yr, x0, x1)
    assert close(got, want)
    for k in range(11):   # and it is a lower bound, as the lemma says
        z = x0 + (x1 - x0) * k / 10.0
        assert got <= c.value_at(z) + 1e-9


@settings(max_examples=100, deadline=None)
@given(st.integers(300, 700), st.integers(260, 400), st.integers(330, 480), st.integers(330, 480),
       st.sampled_from([0.0, 2.0]))
def test_planner_retract_height_is_the_lemmas(ox, bottom, ys, yg, cl):
    """An obstacle hanging from the top between start and goal forces a retract path;
    its height is max(min(ys, yg, min f), y_min)."""
    ws = Workspace(1000.0, 600.0, cl)
    m = Module("m", (100.0, 100.0), Edge.SOUTH, (100.0, float(ys)))
    ob = Module("o", (80.0, 600.0 - bottom), Edge.NORTH, (float(ox), bottom + (600.0 - bottom) / 2.0))
    v = view(ws, m, [Obstacle(ob, Stand(ob.at))])
    goal = (900.0, float(yg))
    result = plan(v, m.at, goal, PROFILE)
    s, g = v.centre(m.at), v.centre(goal)
    floor = v.contour.minimum(s[0], g[0])
    assume(floor >= v.ymin and min(ys, yg) > bottom)   # not split; straight and L-shapes blocked
    assert result.found and result.shape == "retract"
    via = [v.centre(p) for p in result.path]
    y = three_segment.retract_height(s[1], g[1], floor, v.ymin)
    assert via[1] == (s[0], y) and via[2] == (g[0], y)


# --- lemma 7: kinematics -----------------------------------------------------------------

PROFILE = Profile.from_pairs([[2000, 400], [1000, 800]])
accel = st.floats(10, 5000)
speed = st.floats(10, 2000)


@st.composite
def profiles(draw):
    n = draw(st.integers(1, 2))
    v1 = draw(speed)
    pairs = [(draw(accel), v1)]
    if n == 2:
        pairs.append((draw(accel), v1 + draw(st.floats(1, 1000))))
    return pairs


@given(profiles(), st.floats(0, 5000), st.floats(0, 1))
def test_profile_is_the_lemmas(pairs, d, s):
    prof = Profile(tuple(pairs))
    acc, speeds, times, dists = kinematics.prefix(pairs)
    assert (prof._accels, prof._speeds, prof._times, prof._dists) == (tuple(acc), tuple(speeds), tuple(times),
                                                                      tuple(dists))
    P = (acc, speeds, times, dists)
    T = prof.segment_time(d)
    assert close(T, kinematics.segment_time(P, d))
    t = s * T
    assert math.isclose(prof.distance_at(d, t), kinematics.distance_at(P, d, t), rel_tol=1e-9, abs_tol=1e-6)
    assert math.isclose(prof.velocity_at(d, t), kinematics.velocity_at(P, d, t), rel_tol=1e-9, abs_tol=1e-6)


@given(accel, speed, st.floats(0, 5000))
def test_single_stage_time_is_the_closed_form(a, v, d):
    T = Profile(((a, v),)).segment_time(d)
    want = d / v + v / a if d >= v * v / a else 2.0 * math.sqrt(d / a)
    assert math.isclose(T, want, rel_tol=1e-9, abs_tol=1e-9)


# --- lemma 8: start safety ---------------------------------------------------------------

def test_in_progress_perspective_is_the_lemmas():
    """scheduler.placements gives every module the region start_safety assumes:
    swept (from where it is) if moving or committed ahead, else where it is."""
    sched = pytest.importorskip("tether.model.scheduler")
    from tether.model.cspace import Sweep
    path = lambda x: ((x, 100.0), (x, 300.0))
    cases = {  # module: (moving, committed, ahead of the considered move)
        "mv": (True, False, False), "ca": (False, True, True), "cb": (False, True, False), "id": (False, False, False)}
    records, moves = {}, {}
    considered = sched.Move("vk", "rk", "k", path(900.0), precedence=-2, rank=0,
                            predicted_start=0.0, predicted_finish=1.0)
    moves["vk"] = considered
    records["k"] = sched.ModuleRecord("k", (900.0, 100.0), move="vk")
    for i, (mid, (mov, com, ahead)) in enumerate(cases.items()):
        x = 100.0 + 200.0 * i
        if mov or com:
            prec = -1 if ahead else -3
            moves[f"v{mid}"] = sched.Move(f"v{mid}", f"r{mid}", mid, path(x), precedence=prec, rank=0,
                                          predicted_start=0.0, predicted_finish=1.0,
                                          started=0.0 if mov else None)
            records[mid] = sched.ModuleRecord(mid, (x, 100.0), move=f"v{mid}")
        else:
            records[mid] = sched.ModuleRecord(mid, (x, 100.0))
    state = sched.State(modules=records, requests={}, moves=moves, profile=PROFILE)
    got = sched.placements(state, sched.Perspective.IN_PROGRESS, 0.0, considered=considered, exclude="k")
    for mid, (mov, com, ahead) in cases.items():
        kind = start_safety.in_progress_region(mov, com, ahead)
        p = got[mid]
        if kind == "swept":
            assert isinstance(p, Sweep) and p.path[0] == records[mid].at   # cur inside sw
        else:
            assert isinstance(p, Stand) and p.at == records[mid].at


# --- the proofs themselves ------------------------------------------------------------------

@pytest.mark.timeout(180)
def test_all_proofs_pass():
    """Every lemma proved, every wrong twin refuted (about 11 s)."""
    r = subprocess.run([sys.executable, str(ROOT / "proofs" / "run.py")], capture_output=True, text=True,
                       timeout=170, cwd=ROOT)
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-2000:]
    assert "NOT REFUTED" not in r.stdout and "FAILED" not in r.stdout


def test_the_harness_refuses_a_lemma_proved_of_nothing():
    """A lemma whose premises, one of its cases or the antecedent of its
    claim cannot hold proves nothing: prove() fails it (vacuous)."""
    import z3
    from proofs.common import prove
    x, y = z3.Reals("x y")
    assert prove("ok", [x >= 0], z3.Implies(x > 1, x > 0)).ok
    assert "premises" in prove("p", [x > 0, x < 0], x > 5).detail
    r = prove("a", [x < 0], z3.Implies(x > 1, x > 5))          # true, and about no x at all
    assert not r.ok and "antecedent 1" in r.detail
    r = prove("n", [x < 0], z3.And(x < 1, z3.Implies(x < -1, z3.Implies(x > 3, y > 0))))
    assert not r.ok and "antecedent 2" in r.detail           # the nested one: x < -1 and x > 3
    r = prove("q", [], z3.ForAll([y], z3.Implies(z3.And(y > 0, y < 0), x > 0)))
    assert not r.ok and "antecedent 1" in r.detail
    r = prove("c", [x >= 0], x >= 0, cases=[("positive", x >= 0), ("negative", x < 0)])
    assert not r.ok and "case negative" in r.detail


def test_a_twin_keeps_its_lemmas_premises_or_says_what_it_changes():
    """proofs/run.py fails a twin that drops or replaces a premise of its
    lemma unless it says what it changes; adding premises is allowed."""
    import z3
    from proofs.common import Check, shares_premises, unstated_changes
    from proofs.run import MODULES
    x, y = z3.Reals("x y")
    lemma = Check("l", [x > 0, z3.BoolVal(True)], x >= 0)
    assert shares_premises(Check("t", [x > 0, y > 0], x > 1, twin_of="l"), [lemma])
    assert not shares_premises(Check("t", [y > 0], x > 1, twin_of="l"), [lemma])
    assert [t.name for t in unstated_changes([lemma, Check("t", [y > 0], x > 1, twin_of="l")])] == ["t"]
    assert unstated_changes([lemma, Check("t", [y > 0], x > 1, twin_of="l", changes="x unknown")]) == []
    assert unstated_changes([c for mod in MODULES for c in mod.checks()]) == []
