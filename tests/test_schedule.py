"""`tether schedule` and the attributes of §3.1, on small hand-made cells."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from dataclasses import replace

from hypothesis import given, settings
from hypothesis import strategies as st

from tests.geometry_oracle import shadow_poly
from tests.strategies import modules, workspaces
from tether.model.engine import Engine
from tether.model.kinematics import Profile
from tether.model.tolerance import LENGTH
from tether.model.geometry import ContourGeometry
from tether.model.policy import Clashes, contention
from tether.model.scenario import load_scenario
from tether.model.scheduler import RequestRecord, Status
from tether.runtime.schedule import simulate

PROFILE = [[2000, 400], [1000, 800]]


def cell(modules, requests, width=700, height=600, clearance=0):
    return {"workspace": {"width": width, "height": height, "clearance": clearance},
            "modules": modules, "profile": PROFILE, "requests": requests}


def mod(ident, cable, at, size=(100, 100)):
    return {"id": ident, "size": list(size), "cable": cable, "at": list(at)}


def trace(doc):
    return [e.to_json() for e in simulate(load_scenario(doc)).events]


def actions(events, name):
    return [e for e in events if e["action"] == name]


# Figure 1 of the paper, as a chain: m1 can reach its goal only if m2 moves,
# m2 only if m3 moves first, m3 only if m4 does.
FIGURE1 = cell([mod("m1", "south", (50, 150)), mod("m2", "north", (50, 500)), mod("m3", "north", (150, 500)),
                mod("m4", "north", (250, 500)), mod("m5", "east", (450, 300))],
               [{"process": "p1", "module": "m1", "to": [50, 480], "attributes": ["notify"]}])


def test_figure1_cascade_runs_in_post_order():
    ev = trace(FIGURE1)
    commits = actions(ev, "Commit")
    assert [c["module"] for c in commits] == ["m4", "m3", "m2", "m1"]
    assert {c["request"] for c in commits} == {"r1"}
    assert len({c["precedence"] for c in commits}) == 1       # all get the request's precedence
    starts = [e["move"] for e in actions(ev, "Start")]
    assert starts == [c["move"] for c in commits]             # started in post-order
    done = {e["module"]: e["at"] for e in actions(ev, "Complete")}
    assert done["m1"] == [50.0, 480.0]
    assert actions(ev, "Notify") == [{"t": ev[-2]["t"], "action": "Notify", "request": "r1", "process": "p1"}]
    assert ev[-1]["action"] == "Quiesce" and ev[-1]["waiting"] == []


# Two modules on one cable edge cannot pass each other. m1 (north) goes to
# (100, 300): its shadow crosses both west cables, so m2 and m3 must both go
# down, and m3 must pass the place where m2 stands now.
SAME_EDGE = cell([mod("m1", "north", (450, 500)), mod("m2", "west", (200, 250)), mod("m3", "west", (200, 370))],
                 [{"process": "p1", "module": "m1", "to": [100, 300]}])


def test_the_farther_displacement_goes_first_and_takes_its_neighbour_along():
    ev = trace(SAME_EDGE)
    commits = actions(ev, "Commit")
    assert [c["module"] for c in commits] == ["m2", "m3", "m1"]
    done = {e["module"]: e["at"] for e in actions(ev, "Complete")}
    assert done["m1"] == [100.0, 300.0]
    assert done["m2"][1] < done["m3"][1] < 250      # still in order along the edge, both below m1
    assert ev[-1]["waiting"] == []


def test_in_module_order_the_nearer_neighbour_would_block_the_farther(monkeypatch):
    import tether.model.search as search
    monkeypatch.setattr(search._Cascade, "child_key", lambda self, o, place: self.order[o])
    ev = trace(SAME_EDGE)
    assert actions(ev, "Commit") == []
    assert ev[-1]["waiting"][0]["request"] == "r1"


# m5 (west) goes up past m6 (west, above it). The nearest place clear of
# everything for m6 is below m5, which m6 cannot reach past m5; so m6 goes up
# to where m7 (north) stands in the way, and m7 is displaced in turn.
PAST_A_NEIGHBOUR = cell([mod("m5", "west", (200, 170)), mod("m6", "west", (200, 300)),
                         mod("m7", "north", (100, 500))],
                        [{"process": "p1", "module": "m5", "to": [200, 330]}])


def test_a_displacement_destination_is_one_the_module_can_reach():
    ev = trace(PAST_A_NEIGHBOUR)
    commits = actions(ev, "Commit")
    assert [c["module"] for c in commits] == ["m7", "m6", "m5"]
    done = {e["module"]: e["at"] for e in actions(ev, "Complete")}
    assert done["m5"] == [200.0, 330.0] and done["m6"][1] > 330
    assert ev[-1]["waiting"] == []


def test_non_disturbing_waits_instead_of_displacing():
    doc = json.loads(json.dumps(FIGURE1))
    doc["requests"][0]["attributes"] = ["non_disturbing"]
    ev = trace(doc)
    assert actions(ev, "Commit") == []
    assert ev[-1]["waiting"][0]["request"] == "r1"
    assert "occupied by m2" in ev[-1]["waiting"][0]["reason"]


def test_immediate_is_rejected_when_it_cannot_start_now():
    doc = json.loads(json.dumps(FIGURE1))
    doc["requests"][0]["attributes"] = ["immediate"]
    ev = trace(doc)
    (rej,) = actions(ev, "Reject")
    assert rej["request"] == "r1" and rej["reason"].startswith("immediate move cannot start now")
    assert actions(ev, "Commit") == []


def test_immediate_moves_start_at_once():
    doc = cell([mod("m1", "south", (100, 150))], [{"process": "p", "module": "m1", "to": [400, 150],
                                                  "attributes": ["immediate"]}])
    ev = trace(doc)
    assert [e["action"] for e in ev] == ["Submit", "Commit", "Start", "Complete", "Quiesce"]
    assert ev[1]["t"] == ev[2]["t"] == 0.0


def test_straight_line_only_as_a_straight_line():
    blocker = mod("b", "north", (350, 380))
    doc = cell([mod("m1", "south", (100, 300)), blocker],
               [{"process": "p", "module": "m1", "to": [600, 300], "attributes": ["straight_line", "non_disturbing"]}])
    ev = trace(doc)
    assert actions(ev, "Commit") == []
    assert "straight line blocked by b" in ev[-1]["waiting"][0]["reason"]
    doc["requests"][0]["attributes"] = ["straight_line"]   # may displace b out of the straight line
    ev = trace(doc)
    mine = [c for c in actions(ev, "Commit") if c["module"] == "m1"]
    assert len(mine) == 1 and len(mine[0]["path"]) == 2


def test_ownership_locks_out_other_processes_until_release():
    doc = cell([mod("m1", "south", (100, 150))], [
        {"process": "p1", "module": "m1", "to": [200, 150], "attributes": ["acquire"]},
        {"process": "p2", "module": "m1", "to": [500, 150]},
        {"process": "p1", "module": "m1", "to": [300, 150]},
        {"process": "p1", "module": "m1", "to": [250, 150], "attributes": ["release"]},
    ])
    ev = trace(doc)
    completes = actions(ev, "Complete")
    owners = [c["owner"] for c in completes]
    ats = [c["at"][0] for c in completes]
    # p1 acquires, moves while owning, releases; only then does p2's request run.
    assert owners[0] == "p1" and owners[-1] is None
    assert ats[-1] == 500.0
    assert ats.index(500.0) > owners.index(None)


def test_release_by_a_process_that_does_not_own_is_illegal():
    doc = cell([mod("m1", "south", (100, 150))],
               [{"process": "p2", "module": "m1", "to": [200, 150], "attributes": ["release"]}])
    ev = trace(doc)
    (rej,) = actions(ev, "Reject")
    assert "neither owns it" in rej["reason"]


@pytest.mark.parametrize("request_,words", [
    ({"process": "p", "module": "zz", "to": [1, 1]}, "unknown module"),
    ({"process": "p", "module": "m1", "to": [690, 150]}, "outside the workspace"),
    ({"process": "p", "module": "m1", "to": [200, 150], "attributes": ["acquire", "release"]}, "contradictory"),
    ({"process": "p", "module": "m1", "to": [200, 150], "attributes": ["fast"]}, "unknown attribute"),
])
def test_illegal_requests_are_rejected_at_once_and_never_queued(request_, words):
    ev = trace(cell([mod("m1", "south", (100, 150))], [request_]))
    assert [e["action"] for e in ev] == ["Submit", "Reject", "Quiesce"]
    assert words in ev[1]["reason"] and ev[1]["t"] == 0.0


def test_others_wait_in_the_others_queue_not_rejected():
    doc = cell([mod("m1", "south", (100, 150))], [
        {"process": "p1", "module": "m1", "to": [200, 150], "attributes": ["acquire"]},
        {"process": "p2", "module": "m1", "to": [500, 150]},
    ])
    ev = trace(doc)
    assert actions(ev, "Reject") == []
    assert ev[-1]["waiting"] == [{"request": "r2", "reason": "module m1 is owned by p1"}]


def run_cli(*args, stdin: str):
    return subprocess.run([sys.executable, "-m", "tether.runtime.cli", *args], input=stdin,
                          capture_output=True, text=True, timeout=120)


def test_schedule_cli_json_lines_one_array_per_line():
    lines = [json.dumps(FIGURE1), "{not json", json.dumps(cell([mod("m1", "south", (100, 150))], []))]
    out = run_cli("schedule", stdin="\n".join(lines) + "\n")
    answers = [json.loads(line) for line in out.stdout.splitlines()]
    assert len(answers) == 3 and out.returncode == 1
    assert isinstance(answers[0], list) and answers[0][-1]["action"] == "Quiesce"
    assert "error" in answers[1] and answers[1]["error"].startswith("line 2")
    assert answers[2] == [{"t": 0.0, "action": "Quiesce", "waiting": []}]


def test_trace_events_carry_the_required_fields():
    required = {"Submit": {"t", "request", "process", "module", "to", "attributes"},
                "Reject": {"t", "request", "reason"},
                "Commit": {"t", "move", "request", "module", "path", "precedence"},
                "Start": {"t", "move"}, "Complete": {"t", "move", "module", "at", "owner"},
                "Notify": {"t", "request", "process"}, "Quiesce": {"t", "waiting"}}
    for e in trace(FIGURE1):
        assert required[e["action"]] <= set(e), e


def test_a_request_that_must_wait_is_passed_over_only_a_few_times():
    from tether.model.policy import PATIENCE
    # m2 (moving at time 0) reaches down into x in [450, 550] twice; r1 wants m1
    # there, so it would have to wait; r2..r8 are small moves m1 could start at once.
    doc = cell([mod("m1", "south", (100, 150)),
                mod("m2", "north", (500, 500))],
               [{"process": "p1", "module": "m1", "to": [500, 150]}] +
               [{"process": "p2", "module": "m1", "to": [100 + 10 * (k % 2), 150]} for k in range(1, 3 * PATIENCE)],
               height=600)
    doc["modules"][1]["path"] = [[500, 500], [500, 230]] * (2 * PATIENCE) + [[500, 500]]
    ev = trace(doc)
    order = [c["request"] for c in actions(ev, "Commit") if c["module"] == "m1"]
    assert "r1" in order and 1 <= order.index("r1") <= PATIENCE


def test_a_module_works_through_near_moves_first_but_the_oldest_waits_only_a_few_times():
    from tether.model.policy import PATIENCE
    # Every move can start at once; r1 is the far one. Shortest move first
    # (r2, r3, ... in turn), until r1 has been passed over PATIENCE times.
    far = [{"process": "p1", "module": "m1", "to": [600, 150]}]
    near = [{"process": "p1", "module": "m1", "to": [100 + 20 * k, 150]} for k in range(1, PATIENCE + 3)]
    ev = trace(cell([mod("m1", "south", (100, 150))], far + near, width=1200))
    order = [c["request"] for c in actions(ev, "Commit")]
    assert order[:PATIENCE] == [f"r{k}" for k in range(2, 2 + PATIENCE)]
    assert order[PATIENCE] == "r1"
    assert sorted(order) == sorted(f"r{k}" for k in range(1, PATIENCE + 4))


def test_a_module_visits_a_contested_place_before_a_nearer_free_one():
    # m1 could start either move at once: r1 to a free place 60 mm away, r2 to
    # a place 100 mm away that m2's two queued requests also ask for (their
    # shadows would overlap m1's there). The contested one goes first, while
    # m2 still has its own move r3 to make; left for later, m2 and m1 would
    # take turns at that place.
    doc = cell([mod("m1", "south", (520, 150)), mod("m2", "west", (60, 450))],
               [{"process": "p1", "module": "m1", "to": [580, 150]},
                {"process": "p1", "module": "m1", "to": [420, 150]},
                {"process": "p2", "module": "m2", "to": [60, 300]},
                {"process": "p2", "module": "m2", "to": [400, 200]},
                {"process": "p2", "module": "m2", "to": [420, 220]}], width=800, height=700)
    order = [c["request"] for c in actions(trace(doc), "Commit") if c["module"] == "m1"]
    assert order[:2] == ["r2", "r1"]


def test_contention_counts_other_modules_requests_whose_destinations_clash():
    sc = load_scenario(cell([mod("m1", "south", (300, 150)), mod("m2", "west", (60, 450))],
                            [{"process": "p", "module": "m1", "to": [420, 150]},
                             {"process": "p", "module": "m1", "to": [430, 150]},   # same module: not counted
                             {"process": "p", "module": "m2", "to": [400, 200]},   # overlaps m1 at (420, 150)
                             {"process": "p", "module": "m2", "to": [60, 500]}],   # far away
                            width=800, height=700))
    engine = Engine(sc)
    for r in sc.requests:
        engine.submit(r, 0.0)
    queued = engine.state.queued()
    assert [contention(engine.geometry, e, queued) for e in queued] == [1, 1, 2, 0]


def deep(overlap) -> bool:
    """The one rule, read off shapely's intersection: more than LENGTH deep both ways."""
    if overlap.is_empty:
        return False
    x0, y0, x1, y1 = overlap.bounds
    return x1 - x0 > LENGTH and y1 - y0 > LENGTH


@settings(max_examples=150, deadline=None)
@given(st.data())
def test_contention_agrees_with_shapely(data):
    # Against shapely's intersection of the shadows: a clash is an overlap
    # of positive area, counted once per other module's request.
    ws = data.draw(workspaces(max_side=800))
    mods = {f"m{k}": replace(data.draw(modules(ws, f"m{k}")), tool=(0.0, 0.0)) for k in range(3)}
    geo = ContourGeometry(ws, mods, Profile(((2000.0, 400.0),)))
    def place(m):
        w, h = m.size
        return (data.draw(st.floats(w / 2, ws.width - w / 2)), data.draw(st.floats(h / 2, ws.height - h / 2)))
    queued = [RequestRecord(f"r{k}", k, "p", mid, place(mods[mid]), frozenset(), (), Status.QUEUED)
              for k, mid in enumerate(data.draw(st.lists(st.sampled_from(sorted(mods)), min_size=1, max_size=8)))]
    for e in queued:
        mine = shadow_poly(mods[e.module], ws, e.to)
        expected = sum(1 for q in queued if q.module != e.module
                       and deep(mine.intersection(shadow_poly(mods[q.module], ws, q.to))))
        assert contention(geo, e, queued) == expected


@settings(max_examples=100, deadline=None)
@given(st.data())
def test_the_kept_clash_index_counts_as_contention_does(data):
    # The policy keeps which destinations clash across cycles, as requests
    # join and leave the queue; its counts must stay those of contention().
    ws = data.draw(workspaces(max_side=800))
    mods = {f"m{k}": replace(data.draw(modules(ws, f"m{k}")), tool=(0.0, 0.0)) for k in range(3)}
    geo = ContourGeometry(ws, mods, Profile(((2000.0, 400.0),)))
    def place(m):
        w, h = m.size
        return (data.draw(st.floats(w / 2, ws.width - w / 2)), data.draw(st.floats(h / 2, ws.height - h / 2)))
    pool = [RequestRecord(f"r{k}", k, "p", mid, place(mods[mid]), frozenset(), (), Status.QUEUED)
            for k, mid in enumerate(data.draw(st.lists(st.sampled_from(sorted(mods)), min_size=1, max_size=10)))]
    index = Clashes()
    lo = 0
    for _ in range(data.draw(st.integers(1, 5))):   # the queue: a sliding, growing window of the pool
        lo = data.draw(st.integers(lo, len(pool) - 1))
        hi = data.draw(st.integers(lo + 1, len(pool)))
        queued = pool[lo:hi]
        requests = index.update(geo, {e.id: e for e in queued})
        assert [index.count(e, requests) for e in queued] == [contention(geo, e, queued) for e in queued]


def test_a_release_waits_for_the_acquire_it_follows():
    # p1 sends acquire (a long move) and release (a short one) at once. The
    # release is cheaper, but served first it would change nothing and the
    # acquire would then leave m1 owned for good, locking p2 out.
    doc = cell([mod("m1", "south", (100, 150))],
               [{"process": "p1", "module": "m1", "to": [600, 150], "attributes": ["acquire"]},
                {"process": "p1", "module": "m1", "to": [550, 150], "attributes": ["release"]},
                {"process": "p2", "module": "m1", "to": [120, 150]}], width=800)
    ev = trace(doc)
    order = [c["request"] for c in actions(ev, "Commit")]
    assert order.index("r1") < order.index("r2")
    assert [c["owner"] for c in actions(ev, "Complete")][-1] is None
    assert ev[-1]["action"] == "Quiesce" and ev[-1]["waiting"] == []


def test_an_immediate_release_before_its_acquire_has_taken_effect_is_rejected():
    doc = cell([mod("m1", "south", (100, 150))],
               [{"process": "p1", "module": "m1", "to": [600, 150], "attributes": ["acquire"]},
                {"process": "p1", "module": "m1", "to": [550, 150], "attributes": ["release", "immediate"]}],
               width=800)
    rejected = {e["request"]: e["reason"] for e in actions(trace(doc), "Reject")}
    assert "earlier ownership request r1" in rejected["r2"]


def test_a_release_then_an_acquire_leave_the_module_owned():
    # p1 acquires m1 (r1), then lets it go (r2, a long move) and takes it back
    # (r3, a short one). Cheaper, r3 would go first and r2 would then leave
    # m1 free; in the order sent p1 owns m1 at the end.
    doc = cell([mod("m1", "south", (100, 150))],
               [{"process": "p1", "module": "m1", "to": [150, 150], "attributes": ["acquire"]},
                {"process": "p1", "module": "m1", "to": [650, 150], "attributes": ["release"]},
                {"process": "p1", "module": "m1", "to": [600, 150], "attributes": ["acquire"]}], width=800)
    ev = trace(doc)
    assert [c["request"] for c in actions(ev, "Commit")] == ["r1", "r2", "r3"]
    assert [c["owner"] for c in actions(ev, "Complete")] == ["p1", None, "p1"]


def test_a_second_release_is_served_too():
    doc = cell([mod("m1", "south", (100, 150))],
               [{"process": "p1", "module": "m1", "to": [150, 150], "attributes": ["acquire"]},
                {"process": "p1", "module": "m1", "to": [600, 150], "attributes": ["release"]},
                {"process": "p1", "module": "m1", "to": [300, 150], "attributes": ["release"]}], width=800)
    ev = trace(doc)
    assert [c["owner"] for c in actions(ev, "Complete")] == ["p1", None, None]
    assert ev[-1]["waiting"] == []


def test_a_request_blocked_by_an_owned_module_names_the_owner():
    doc = cell([mod("m1", "south", (600, 300)), mod("m2", "west", (300, 100))],
               [{"process": "p2", "module": "m2", "to": [300, 100], "attributes": ["acquire"]},
                {"process": "p1", "module": "m1", "to": [100, 300]}])
    waiting = trace(doc)[-1]["waiting"]
    assert waiting == [{"request": "r2",
                        "reason": "destination occupied by m2, which cannot be displaced: m2 is owned by p2"}]
