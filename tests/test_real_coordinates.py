"""Real coordinates, end to end: every valid scenario plans, schedules and validates.

Worlds come from tether.runtime.worlds (the soak's generator) driven by
Hypothesis, so a failure shrinks: real numbers with many decimals, modules
touching within a hair (1e-12 to 1e-9 mm either way), a 10 m platen, all
four cable edges, moving modules, legal and illegal requests. Each world
goes through soak.check: the loader, `plan` (the path starts and ends
exactly where asked), `schedule`, `validate` (the trace must be whole and
valid) and the independent rectangle monitor (no two shadows overlap at any
sampled instant); every request is done, rejected, or waiting with a reason.
"""

from __future__ import annotations

import json

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.strategies import HypothesisSource
from tether.model.scenario import load_scenario
from tether.model.tolerance import LENGTH
from tether.runtime.monitor import Monitor
from tether.runtime.plan import plan_answer
from tether.runtime.schedule import simulate
from tether.runtime.soak import check, soak
from tether.runtime.worlds import RandomSource, world

PROFILE = [[2000, 400], [1000, 800]]


def clean(doc: dict) -> None:
    got = check(doc)
    assert got.crash is None, got.crash
    assert got.collision is None, got.collision
    assert got.problems == [], got.problems


@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                                           HealthCheck.large_base_example])
@given(st.data())
def test_random_real_worlds_run_clean(data):
    clean(world(HypothesisSource(data)))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                                           HealthCheck.large_base_example])
@given(st.data())
def test_crowded_worlds_on_a_ten_metre_platen(data):
    clean(world(HypothesisSource(data), modules=(6, 10), requests=(8, 16), big=1.0))


def test_the_issue_case_schedules():
    """One module, one decimal: the path used to start at 322.70000000000005."""
    doc = {"workspace": {"width": 1200, "height": 900, "clearance": 2},
           "modules": [{"id": "m1", "size": [120, 120], "cable": "north", "at": [322.7, 212.9]}],
           "profile": PROFILE, "requests": [{"process": "p1", "module": "m1", "to": [880.4, 637.1]}]}
    sc = load_scenario(doc)
    assert plan_answer(sc) == {"path": [[322.7, 212.9], [880.4, 637.1]]}
    clean(doc)


def test_one_decimal_worlds_schedule_cleanly():
    """The issue's population: 3-8 modules, all edges, a dozen requests, one decimal."""
    for seed in range(40):
        doc = world(RandomSource(10_000 + seed), requests=(12, 12))
        for m in doc["modules"]:
            m["at"] = [round(v, 1) for v in m["at"]]
            m.pop("path", None)
        for r in doc["requests"]:
            r["to"] = [round(v, 1) for v in r["to"]]
        try:
            load_scenario(doc)
        except Exception:
            continue   # rounding made two shadows overlap
        clean(doc)


def side_by_side(hair: float, cable: str = "south") -> dict:
    """Two modules whose shadows touch, or overlap/gap by a hair, along x."""
    return {"workspace": {"width": 1000.0, "height": 800.0, "clearance": 1.5},
            "modules": [{"id": "a", "size": [100.25, 90.5], "cable": cable, "at": [300.125, 400.3]},
                        {"id": "b", "size": [80.75, 120.0], "cable": cable,
                         "at": [300.125 + (100.25 + 80.75) / 2 + 3.0 + hair, 400.3]}],
            "profile": PROFILE, "requests": []}


def test_touching_within_the_tolerance_is_not_a_collision():
    for cable in ("south", "north"):
        for hair in (0.0, 1e-12, -1e-12, 1e-9, -1e-9, -0.9 * LENGTH):
            doc = side_by_side(hair, cable)
            load_scenario(doc)     # accepted: touching
            doc["requests"] = [{"process": "p", "module": "a", "to": [300.125, 200.75]},
                               {"process": "p", "module": "b", "to": [doc["modules"][1]["at"][0], 250.5]}]
            clean(doc)
            run = simulate(load_scenario(doc))   # and both move: touching blocks nothing
            assert {e.module for e in run.events if type(e).__name__ == "Complete"} == {"a", "b"}, (cable, hair)


def test_overlapping_by_more_than_the_tolerance_is_refused():
    for hair in (-2 * LENGTH, -1e-3):
        try:
            load_scenario(side_by_side(hair))
        except Exception as exc:
            assert "overlaps the shadow of module 'a'" in str(exc)
        else:
            raise AssertionError(f"an overlap of {-hair} mm was accepted")


def depth(a, b) -> float:
    """How deep two boxes (x0, y0, x1, y1) overlap: the lesser overlap of the two axes."""
    return min(min(a[2], b[2]) - max(a[0], b[0]), min(a[3], b[3]) - max(a[1], b[1]))


def test_the_models_own_contacts_are_made_at_overlap_zero():
    """Where a module comes to rest against another (a displaced module
    parked beside its neighbour, a retraction to the contour), their
    shadows touch at overlap 0 up to rounding: never near the threshold
    LENGTH, where rounding could turn a contact into a collision."""
    from tether.runtime.monitor import Body, shadow
    contacts = 0
    for seed in range(150):
        doc = world(RandomSource(50_000 + seed), requests=(6, 12))
        ws = doc["workspace"]
        run = simulate(load_scenario(doc))
        bodies = {m["id"]: Body(tuple(m["size"]), m["cable"], tuple(m.get("tool", [0.0, 0.0])))
                  for m in doc["modules"]}
        moved = {e.module for e in run.events if type(e).__name__ == "Complete"}
        boxes = {mid: shadow(bodies[mid], u.at, ws["width"], ws["height"], ws["clearance"])
                 for mid, u in run.state.modules.items()}
        for a in moved:
            for b in boxes:
                if b != a:
                    d = depth(boxes[a], boxes[b])
                    assert not (1e-8 < d <= LENGTH), (seed, a, b, d)
                    contacts += -1e-8 <= d <= 1e-8
    assert contacts > 20   # the property was exercised


def test_short_soak():
    """`make soak` in small: a few hundred seeded worlds, nothing fails."""
    report = soak(0, seed=1, worlds=300)
    assert report.failures == [], report.failures[:5]
    assert report.collisions == 0 and report.crashes == 0
    assert report.requests > 1000 and report.module_seconds > 1000


def test_the_monitor_sees_a_collision():
    """The independent check can fail: a forged Start through a standing module."""
    doc = {"workspace": {"width": 700.0, "height": 600.0},
           "modules": [{"id": "m1", "size": [100.0, 100.0], "cable": "south", "at": [100.0, 150.0]},
                       {"id": "m2", "size": [100.0, 100.0], "cable": "north", "at": [350.0, 230.0]}],
           "profile": PROFILE}
    events = [{"t": 0.0, "action": "Commit", "move": "v1", "request": "r1", "module": "m1",
               "path": [[100.0, 150.0], [600.0, 150.0]], "precedence": -1},
              {"t": 0.0, "action": "Start", "move": "v1", "module": "m1"}]
    hits = Monitor(json.loads(json.dumps(doc))).feed(events)
    assert [(h.a, h.b) for h in hits] == [("m1", "m2")]


@settings(max_examples=300, deadline=None)
@given(st.data())
def test_the_monitors_sweep_finds_the_pairs_all_pairs_find(data):
    """runtime.monitor.collisions prunes by left edges; it must report
    exactly the pairs that comparing every pair reports, in the same order,
    on modules placed the way the hardware reports them: real coordinates,
    shadows touching within a hair, edges on the platen's border."""
    from tether.model.tolerance import LENGTH, boxes_collide
    from tether.runtime.monitor import Body, collisions, shadow
    width, height = 1000.0, 800.0
    n = data.draw(st.integers(2, 12))
    cables = ("south", "north", "west", "east")
    bodies = {f"m{k}": Body((data.draw(st.floats(20, 200)), data.draw(st.floats(20, 200))),
                            data.draw(st.sampled_from(cables)), (0.0, 0.0)) for k in range(n)}
    positions = {}
    for k, mid in enumerate(bodies):
        if k and data.draw(st.booleans()):   # just touching (or a hair into) the one before, along x
            prev = f"m{k - 1}"
            px, py = positions[prev]
            gap = data.draw(st.sampled_from((0.0, LENGTH / 2, LENGTH, 2 * LENGTH, -LENGTH, 1e-9)))
            x = px + bodies[prev].size[0] / 2 + bodies[mid].size[0] / 2 + gap
            positions[mid] = (min(max(x, 0.0), width), py)
        else:
            positions[mid] = (data.draw(st.floats(0, width)), data.draw(st.floats(0, height)))
    boxes = [(mid, shadow(bodies[mid], positions[mid], width, height, 2.0)) for mid in bodies]
    want = [(a, b) for i, (a, ra) in enumerate(boxes) for b, rb in boxes[i + 1:] if boxes_collide(ra, rb)]
    assert collisions(bodies, positions, width, height, 2.0) == want
    # The daemon's memo of last shadows: a tick before, some modules stood
    # elsewhere (or a hair away); this tick's answer must be the same.
    memo: dict = {}
    before = {mid: (p if data.draw(st.booleans()) else (p[0] + data.draw(st.sampled_from((1e-9, 5.0))), p[1]))
              for mid, p in positions.items()}
    collisions(bodies, before, width, height, 2.0, memo)
    assert collisions(bodies, positions, width, height, 2.0, memo) == want


def test_the_monitors_sweep_keeps_an_overlap_of_half_a_millimetre():
    """The sweep's stopping rule at its edge: two shadows side by side that
    overlap by 0.5 mm along x are a collision, whatever the order the sweep
    meets them in."""
    from tether.runtime.monitor import Body, collisions
    bodies = {"a": Body((100.0, 100.0), "south", (0.0, 0.0)), "b": Body((100.0, 100.0), "south", (0.0, 0.0))}
    for xa, xb in ((100.0, 199.5), (199.5, 100.0)):
        assert collisions(bodies, {"a": (xa, 50.0), "b": (xb, 50.0)}, 1000.0, 800.0, 0.0) == [("a", "b")]
    assert collisions(bodies, {"a": (100.0, 50.0), "b": (200.0, 50.0)}, 1000.0, 800.0, 0.0) == []   # touching
