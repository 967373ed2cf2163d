"""`tether validate`: schedule traces replay cleanly; broken traces are refused with the right reason."""

from __future__ import annotations

import copy
import dataclasses
import json
import random
import subprocess
import sys

import pytest

from tether.model.errors import ScenarioError
from tether.model.scenario import load_scenario
from tether.model.engine import Settings
from tether.runtime.schedule import simulate
from tether.model.replay import validate
from tether.runtime.validate import TraceError, parse_trace
from tests.test_schedule import FIGURE1, cell, mod

ATTRIBUTES = [[], [], ["notify"], ["immediate"], ["immediate", "notify"], ["acquire"], ["acquire", "notify"],
              ["release"], ["release", "notify"], ["straight_line"], ["non_disturbing"], ["simple"]]


def trace(doc) -> list[dict]:
    return [e.to_json() for e in simulate(load_scenario(doc)).events]


def check(doc, events):
    return validate(load_scenario(doc), [(i + 1, e) for i, e in enumerate(events)])


def index_of(events, action, **fields) -> int:
    """0-based index of the first event with that action and fields."""
    return next(i for i, e in enumerate(events)
                if e["action"] == action and all(e.get(k) == v for k, v in fields.items()))


def refused(doc, events, words, at=None):
    verdict = check(doc, events)
    assert not verdict.valid, "the mutated trace was accepted"
    v = verdict.violation
    assert words in v.reason, str(v)
    if at is not None:
        assert v.index == at + 1, str(v)
    return v


# --- every trace tether schedule writes validates ------------------------------

def random_cell(rng: random.Random) -> dict:
    """A small cell of 2-6 modules on mixed cable edges, with mixed requests from three processes."""
    width, height, clearance = rng.randint(500, 900), rng.randint(400, 800), rng.choice([0, 0, 2])
    modules: list[dict] = []
    for _ in range(60):
        if len(modules) == rng.randint(2, 6):
            break
        w, h = rng.randint(60, 140), rng.randint(60, 140)
        m = {"id": f"m{len(modules) + 1}", "size": [w, h], "cable": rng.choice(["south", "north", "east", "west"]),
             "at": [rng.randint(w // 2, width - w // 2), rng.randint(h // 2, height - h // 2)]}
        try:
            load_scenario(cell(modules + [m], [], width, height, clearance))
        except ScenarioError:
            continue
        modules.append(m)
    requests = []
    for _ in range(rng.randint(1, 7)):
        m = rng.choice(modules)
        requests.append({"process": rng.choice(["p1", "p2", "p3"]), "module": m["id"],
                         "to": [rng.randint(30, width - 30), rng.randint(30, height - 30)],
                         "attributes": rng.choice(ATTRIBUTES)})
    return cell(modules, requests, width, height, clearance)


def test_every_schedule_trace_validates():
    seen = {"cascade": 0, "immediate": 0, "owner": 0, "notify": 0, "reject": 0}
    for seed in range(300):
        doc = random_cell(random.Random(seed))
        ev = trace(doc)
        verdict = check(doc, ev)
        assert verdict.valid, f"seed {seed}: {verdict}"
        assert str(verdict) == f"valid: {len(ev)} events"
        seen["cascade"] += any(e["action"] == "Commit" and e.get("rank", 0) > 0 for e in ev)
        seen["immediate"] += any(e["action"] == "Start" and e["t"] == 0 for e in ev)
        seen["owner"] += any(e["action"] == "Complete" and e["owner"] for e in ev)
        seen["notify"] += any(e["action"] == "Notify" for e in ev)
        seen["reject"] += any(e["action"] == "Reject" for e in ev)
    assert all(n >= 5 for n in seen.values()), seen     # the loop exercises what it claims to


def test_any_choice_across_modules_gives_a_valid_trace():
    # The policy's choice across modules is free (the spec leaves it open):
    # random choices still give traces the model's rules accept.
    differ = 0
    for seed in range(60):
        doc = random_cell(random.Random(seed))
        rng = random.Random(seed)
        run = simulate(load_scenario(doc), Settings(choose=lambda picks: rng.randrange(len(picks))))
        ev = [e.to_json() for e in run.events]
        verdict = check(doc, ev)
        assert verdict.valid, f"seed {seed}: {verdict}"
        differ += ev != trace(doc)
    assert differ >= 5      # the choice was really exercised


@pytest.mark.parametrize("doc", [
    FIGURE1,
    cell([mod("m1", "south", (100, 150))], [
        {"process": "p1", "module": "m1", "to": [200, 150], "attributes": ["acquire"]},
        {"process": "p2", "module": "m1", "to": [500, 150]},
        {"process": "p1", "module": "m1", "to": [300, 150]},
        {"process": "p1", "module": "m1", "to": [250, 150], "attributes": ["release"]}]),
    cell([mod("m1", "south", (100, 150)), mod("m2", "north", (500, 450))], [
        {"process": "p", "module": "m1", "to": [400, 150], "attributes": ["immediate"]},
        {"process": "p", "module": "m2", "to": [200, 450], "attributes": ["notify", "straight_line"]}]),
], ids=["figure1", "ownership", "immediate"])
def test_hand_made_traces_validate(doc):
    assert check(doc, trace(doc)).valid


def test_a_motion_under_way_at_time_zero_is_replayed():
    moving = dict(mod("m1", "south", (100, 150)), path=[[100, 150], [300, 150]])
    doc = cell([moving, mod("m2", "north", (500, 450))],
               [{"process": "p", "module": "m1", "to": [100, 300]}])
    assert check(doc, trace(doc)).valid


# --- mutated traces are refused -------------------------------------------------

SIMPLE = cell([mod("m1", "south", (100, 150))],
              [{"process": "p1", "module": "m1", "to": [400, 150], "attributes": ["notify"]}])
OWNERSHIP = cell([mod("m1", "south", (100, 150))],
                 [{"process": "p1", "module": "m1", "to": [200, 150], "attributes": ["acquire"]}])
IMMEDIATE = cell([mod("m1", "south", (100, 150))],
                 [{"process": "p", "module": "m1", "to": [400, 150], "attributes": ["immediate"]}])


def test_early_completion_is_a_time_the_kinematics_cannot_produce():
    ev = trace(FIGURE1)
    k = index_of(ev, "Complete", module="m1")
    ev[k]["t"] -= 0.01
    refused(FIGURE1, ev, "a time the kinematics cannot produce", at=k)


def test_late_completion_is_refused_too():
    ev = trace(SIMPLE)
    k = index_of(ev, "Complete")
    for e in ev[k:]:
        e["t"] += 0.5
    refused(SIMPLE, ev, "no Complete was recorded", at=k)


def test_missing_commit_of_a_single_move():
    ev = trace(SIMPLE)
    del ev[index_of(ev, "Commit")]
    refused(SIMPLE, ev, "never committed", at=index_of(ev, "Start"))


def test_missing_commit_of_a_cascade_root():
    ev = trace(FIGURE1)
    del ev[index_of(ev, "Commit", module="m1")]
    refused(FIGURE1, ev, "without the move of its own module m1", at=index_of(ev, "Commit"))


def test_missing_displacement_commit_leaves_the_path_blocked():
    ev = trace(FIGURE1)
    del ev[index_of(ev, "Commit", module="m2")]
    v = refused(FIGURE1, ev, "not free in the STATIC perspective")
    assert v.action == "Commit" and "m2" in v.reason


def test_double_start():
    ev = trace(SIMPLE)
    k = index_of(ev, "Start")
    ev.insert(k + 1, dict(ev[k]))
    refused(SIMPLE, ev, "double start", at=k + 1)


def test_start_before_its_commit():
    ev = trace(SIMPLE)
    c, s = index_of(ev, "Commit"), index_of(ev, "Start")
    ev[c], ev[s] = ev[s], ev[c]
    refused(SIMPLE, ev, "never committed", at=c)


def test_root_started_before_the_in_progress_perspective_allows_it():
    ev = trace(FIGURE1)
    root = ev[index_of(ev, "Commit", module="m1")]["move"]
    start = ev.pop(index_of(ev, "Start", move=root))
    k = index_of(ev, "Start") + 1
    ev.insert(k, dict(start, t=0.0))
    v = refused(FIGURE1, ev, "a move started before the IN_PROGRESS perspective allowed it", at=k)
    assert "m2" in v.reason


def test_reject_of_a_legal_request():
    ev = trace(SIMPLE)
    ev = [ev[0], {"t": 0.0, "action": "Reject", "request": "r1", "reason": "no"},
          {"t": 0.0, "action": "Quiesce", "waiting": []}]
    refused(SIMPLE, ev, "rejected a legal request", at=1)


def test_reject_of_an_immediate_request_that_could_start():
    ev = trace(IMMEDIATE)
    ev = [ev[0], {"t": 0.0, "action": "Reject", "request": "r1", "reason": "busy"}]
    refused(IMMEDIATE, ev, "could start now", at=1)


def test_an_illegal_request_must_be_rejected():
    doc = cell([mod("m1", "south", (100, 150))], [{"process": "p", "module": "m1", "to": [690, 150]}])
    ev = trace(doc)
    del ev[index_of(ev, "Reject")]
    refused(doc, ev, "not rejected at once", at=0)


def test_an_immediate_move_starts_at_its_commit():
    ev = trace(IMMEDIATE)
    s = index_of(ev, "Start")
    for e in ev[s:]:
        e["t"] += 0.1
    refused(IMMEDIATE, ev, "must start at the commit time", at=index_of(ev, "Commit"))


def test_complete_with_the_wrong_owner():
    ev = trace(OWNERSHIP)
    k = index_of(ev, "Complete")
    assert ev[k]["owner"] == "p1"
    ev[k]["owner"] = None
    refused(OWNERSHIP, ev, "wrong owner", at=k)


def test_missing_notify():
    ev = trace(FIGURE1)
    del ev[index_of(ev, "Notify")]
    refused(FIGURE1, ev, "no Notify", at=index_of(ev, "Complete", module="m1"))


def test_notify_for_a_request_without_notify():
    ev = trace(OWNERSHIP)
    k = index_of(ev, "Complete")
    ev.insert(k + 1, {"t": ev[k]["t"], "action": "Notify", "request": "r1", "process": "p1"})
    refused(OWNERSHIP, ev, "without the notify attribute", at=k + 1)


def test_time_never_goes_backwards():
    ev = trace(FIGURE1)
    k = index_of(ev, "Complete", module="m2")
    ev[k + 1]["t"] = ev[k]["t"] - 0.5
    refused(FIGURE1, ev, "time goes backwards", at=k + 1)


def test_a_lost_request():
    doc = copy.deepcopy(FIGURE1)
    doc["requests"][0]["attributes"] = ["non_disturbing"]
    ev = trace(doc)
    assert ev[-1]["waiting"]
    ev[-1]["waiting"] = []
    refused(doc, ev, "request lost: r1", at=len(ev) - 1)


def test_a_request_listed_as_waiting_that_is_done():
    ev = trace(SIMPLE)
    ev[-1]["waiting"] = [{"request": "r1", "reason": "?"}]
    refused(SIMPLE, ev, "listed as waiting but is done")


def test_unknown_move_and_malformed_event():
    ev = trace(SIMPLE)
    refused(SIMPLE, ev[:1] + [{"t": 0.0, "action": "Start", "move": "v9"}], "unknown move v9", at=1)
    refused(SIMPLE, ev[:1] + [{"t": 0.0, "action": "Jump"}], "unknown action", at=1)
    refused(SIMPLE, [dict(ev[0], to=[1])], "field 'to'", at=0)
    refused(SIMPLE, ev + [dict(ev[-1])], "after the Quiesce", at=len(ev))


def test_a_collision_is_found_by_sampling():
    # A world with m1 already moving straight through m2: the loader refuses
    # it (test_scenario), so it is built as a value here. Nothing the
    # scheduler decides can prevent the collision, and the samples must see it.
    doc = cell([mod("m1", "south", (100, 150)), mod("m2", "north", (350, 230))], [])
    sc = load_scenario(doc)
    sc = dataclasses.replace(sc, modules=(dataclasses.replace(sc.modules[0], path=((100.0, 150.0), (600.0, 150.0))),
                                          sc.modules[1]))
    ev = [e.to_json() for e in simulate(sc).events]
    verdict = validate(sc, [(i + 1, e) for i, e in enumerate(ev)])
    assert not verdict.valid and "collision between m1 and m2 at t=" in verdict.violation.reason
    assert verdict.violation.action == "Complete"


def test_a_straight_line_request_moves_in_one_segment():
    doc = cell([mod("m1", "south", (100, 150))],
               [{"process": "p", "module": "m1", "to": [400, 150], "attributes": ["straight_line"]}])
    ev = trace(doc)
    k = index_of(ev, "Commit")
    ev[k]["path"] = [[100.0, 150.0], [100.0, 100.0], [400.0, 100.0], [400.0, 150.0]]
    refused(doc, ev, "straight_line request moved along 3 segments", at=k)


def test_an_owned_module_moves_only_for_its_owner():
    doc = cell([mod("m1", "south", (100, 150))], [
        {"process": "p1", "module": "m1", "to": [200, 150], "attributes": ["acquire"]},
        {"process": "p2", "module": "m1", "to": [500, 150]}])
    ev = trace(doc)
    done = index_of(ev, "Complete")
    forged = [{"t": ev[done]["t"], "action": "Commit", "move": "vx", "request": "r2", "module": "m1",
               "path": [[200.0, 150.0], [500.0, 150.0]], "precedence": -5}]
    refused(doc, ev[:done + 1] + forged, "owned by p1", at=done + 1)


def test_garbled_traces_get_a_verdict_never_an_exception():
    for seed in range(60):
        rng = random.Random(1000 + seed)
        doc = random_cell(rng)
        ev = trace(doc)
        for _ in range(4):
            m = copy.deepcopy(ev)
            k = rng.randrange(len(m))
            kind = rng.choice(["delete", "duplicate", "swap", "shift", "field"])
            if kind == "delete":
                del m[k]
            elif kind == "duplicate":
                m.insert(k, copy.deepcopy(m[k]))
            elif kind == "swap" and k + 1 < len(m):
                m[k], m[k + 1] = m[k + 1], m[k]
            elif kind == "shift":
                m[k]["t"] += rng.choice([-0.3, -0.01, 0.01, 0.3])
            else:
                m[k][rng.choice(list(m[k]))] = rng.choice([None, 0, "x", [1], [1, 2], {"a": 1}, -3, True])
            check(doc, m)   # a Verdict either way


# --- reading traces ----------------------------------------------------------------

def test_parse_trace_reads_lines_and_arrays_with_their_line_numbers():
    events = trace(SIMPLE)
    lines = "\n".join(json.dumps(e) for e in events)
    assert [n for n, _ in parse_trace(lines)] == list(range(1, len(events) + 1))
    pretty = "[\n" + ",\n".join(json.dumps(e) for e in events) + "\n]\n"
    assert parse_trace(pretty) == [(i + 2, e) for i, e in enumerate(events)]
    assert [e for _, e in parse_trace(json.dumps(events))] == events
    with pytest.raises(TraceError, match="line 2"):
        parse_trace(lines.replace("\n", "\n{oops\n", 1))


# --- the command line -----------------------------------------------------------------

def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "tether.runtime.cli", *args],
                          capture_output=True, text=True, timeout=120)


def test_cli_exit_codes(tmp_path):
    scenario = tmp_path / "figure1.json"
    scenario.write_text(json.dumps(FIGURE1))
    ev = trace(FIGURE1)
    good = tmp_path / "good.jsonl"
    good.write_text("\n".join(json.dumps(e) for e in ev) + "\n")
    out = run_cli("validate", str(scenario), str(good))
    assert (out.returncode, out.stdout) == (0, f"valid: {len(ev)} events\n"), out.stderr

    array = tmp_path / "good.json"
    array.write_text(json.dumps(ev))
    assert run_cli("validate", str(scenario), str(array)).returncode == 0

    bad_ev = copy.deepcopy(ev)
    k = index_of(bad_ev, "Complete", module="m1")
    bad_ev[k]["t"] -= 0.01
    bad = tmp_path / "bad.jsonl"
    bad.write_text("\n".join(json.dumps(e) for e in bad_ev) + "\n")
    out = run_cli("validate", str(scenario), str(bad))
    assert out.returncode == 1
    assert out.stdout.startswith(f"invalid at event {k + 1} (line {k + 1}): Complete {bad_ev[k]['move']}: "
                                 "a time the kinematics cannot produce")

    broken = tmp_path / "broken.jsonl"
    broken.write_text(json.dumps(ev[0]) + "\n{not json\n")
    out = run_cli("validate", str(scenario), str(broken))
    assert out.returncode == 2 and "line 2" in out.stderr and "not valid JSON" in out.stderr

    bad_scenario = tmp_path / "bad-scenario.json"
    doc = copy.deepcopy(FIGURE1)
    doc["modules"][0]["size"] = [0, 100]
    bad_scenario.write_text(json.dumps(doc))
    out = run_cli("validate", str(bad_scenario), str(good))
    assert out.returncode == 2 and "modules[0].size[0]" in out.stderr

    out = run_cli("validate", str(scenario), str(tmp_path / "missing.jsonl"))
    assert out.returncode == 2 and "cannot read" in out.stderr


# --- cancel and leave ----------------------------------------------------------------

def engine_trace():
    """Three processes; p2 withdraws a queued request, p3 leaves with two queued."""
    from tether.model.engine import Engine
    from tether.model.world import Request
    doc = cell([mod("m1", "south", (100, 150)), mod("m2", "north", (500, 450))], [])
    sc = load_scenario(doc)
    engine = Engine(sc)
    out = []
    for r in [Request("p1", "m1", (300.5, 150.0)), Request("p2", "m1", (400.0, 200.0)),
              Request("p3", "m1", (150.0, 300.0)), Request("p3", "m2", (450.0, 400.0)),
              Request("p3", "m1", (120.0, 150.0))]:
        out += engine.submit(r, 0.0).events
    out += engine.cycle(0.0).events
    out += engine.cancel("r2", "p2", 0.0).events
    out += engine.leave("p3", 0.2).events
    t = 0.2
    while engine.moving():
        t = engine.wake(t)
        for mv in [mv for mv in engine.state.moves.values() if mv.started is not None and mv.predicted_finish <= t]:
            out += engine.completed(mv.module, mv.path[-1], mv.predicted_finish).events
        out += engine.cycle(t).events
    out.append(engine.quiesce(t))
    return doc, [e.to_json() for e in out]


def test_a_trace_with_cancels_and_a_leaving_process_validates():
    doc, ev = engine_trace()
    actions = [e["action"] for e in ev]
    assert "Leave" in actions and actions.count("Cancel") >= 2
    verdict = check(doc, ev)
    assert verdict.valid and verdict.complete, verdict


def test_a_leave_must_be_followed_by_the_cancels_of_what_it_withdrew():
    doc, ev = engine_trace()
    k = index_of(ev, "Leave")
    assert ev[k + 1]["action"] == "Cancel"
    refused(doc, ev[:k + 1] + ev[k + 2:], "its process left, but request", at=k)
    as_reject = dict(ev[k + 1], action="Reject", reason="process p3 left")
    del as_reject["process"]
    refused(doc, ev[:k + 1] + [as_reject] + ev[k + 2:], "rejected a legal request", at=k + 1)


def test_a_committed_request_cannot_be_cancelled():
    doc, ev = engine_trace()
    k = index_of(ev, "Cancel", request="r2")
    forged = dict(ev[k], request="r5", process="p3")     # r5, the shortest move, is moving by then
    refused(doc, ev[:k] + [forged] + ev[k + 1:], "a committed move cannot be cancelled", at=k)


def test_only_its_process_may_cancel_a_request():
    doc, ev = engine_trace()
    k = index_of(ev, "Cancel", request="r2")
    refused(doc, ev[:k] + [dict(ev[k], process="p1")] + ev[k + 1:], "only its process may cancel it", at=k)


# --- the model's commit guard judges every commitment -------------------------------------

def test_a_commit_through_a_standing_module_is_refused_by_the_models_guard():
    doc = cell([mod("m1", "south", (100, 150)), mod("m2", "north", (350, 420))],
               [{"process": "p", "module": "m1", "to": [600, 150]}])
    ev = trace(doc)
    k = index_of(ev, "Commit")
    ev[k]["path"] = [[100.0, 150.0], [100.0, 400.0], [600.0, 400.0], [600.0, 150.0]]   # over the top, through m2
    refused(doc, ev, "not free in the STATIC perspective (it hits m2)", at=k)


def test_a_displacement_of_four_segments_is_refused():
    ev = trace(FIGURE1)
    k = index_of(ev, "Commit")          # m4's displacement, the first of the cascade
    p = ev[k]["path"]
    ev[k]["path"] = [p[0], [p[0][0], p[0][1] - 1], [p[0][0] + 1, p[0][1] - 1], [p[0][0] + 1, p[0][1]], p[-1]]
    refused(FIGURE1, ev, "the path of m4 has 4 segments (at most 3)")


def test_an_immediate_move_must_be_free_in_the_committed_perspective():
    # m2 is moving away, north; an immediate m1 move forged to start at once into its sweep.
    doc = cell([mod("m1", "south", (100, 150)), dict(mod("m2", "north", (600, 200)), path=[[600, 200], [600, 450]])],
               [{"process": "p", "module": "m1", "to": [600, 150], "attributes": ["immediate"]}])
    ev = trace(doc)
    assert ev[1]["action"] == "Reject"                    # the model rejects it: it cannot start now
    forged = [ev[0], {"t": 0.0, "action": "Commit", "move": "vx", "request": "r1", "module": "m1",
                      "path": [[100.0, 150.0], [600.0, 150.0]], "precedence": -1},
              {"t": 0.0, "action": "Start", "move": "vx", "module": "m1"}]
    refused(doc, forged, "starts at once but is not free in the COMMITTED perspective", at=1)


def test_a_request_from_a_process_that_has_left_is_a_violation_not_a_crash():
    doc, ev = engine_trace()
    k = index_of(ev, "Leave")
    late = {"t": ev[k]["t"], "action": "Submit", "request": "r9", "process": "p3", "module": "m1",
            "to": [200.0, 150.0], "attributes": []}
    refused(doc, ev[:k + 2] + [late] + ev[k + 2:], "process p3 has left", at=k + 2)


def test_a_quiesce_may_not_list_a_request_that_can_be_committed():
    ev = trace(SIMPLE)
    listed = [ev[0], {"t": 0.0, "action": "Quiesce", "waiting": [{"request": "r1", "reason": "blocked"}]}]
    refused(SIMPLE, listed, "it can be committed now", at=1)


def test_every_quiesce_of_a_random_run_lists_only_requests_that_cannot_be_committed():
    rng = random.Random(11)
    listed = 0
    for _ in range(40):
        doc = random_cell(rng)
        events = trace(doc)
        assert events[-1]["action"] == "Quiesce"
        listed += len(events[-1]["waiting"])
        verdict = check(doc, events)
        assert verdict.valid, str(verdict)
    assert listed > 0   # the check had requests to look at
