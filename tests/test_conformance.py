"""The model's scheduler on the spec's grid against TLC's state graph (MC2, MCEdge, MCLeave: fast slice).

`make conformance` runs the same check on every conformance configuration.
"""

from __future__ import annotations

import dataclasses
import json
import shutil

import pytest
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, rule

import tether.model.engine as engine
import tether.model.search as search
import tether.model.policy as policy
import tether.model.scheduler as scheduler
from tether.verify import conformance as C
from tether.verify import spec_dir

pytestmark = pytest.mark.skipif(shutil.which("java") is None, reason="TLC needs java")


def conforms(graph, name: str) -> C.Report:
    """Every state of TLC's graph, every edge: the model's and TLC's agree."""
    report = C.check(graph, name)
    assert report.ok, "\n".join(report.problems)
    assert report.matched == report.edges > 0
    return report


@pytest.fixture(scope="module")
def mc2():
    return C.explore("MC2", progress=None)


def test_mc2_every_state_every_edge(mc2):
    report = conforms(mc2, "MC2")
    recorded = {m["name"]: m for m in json.load(open(spec_dir() / "models.json"))["models"]}
    assert report.states == recorded["MC2"]["distinct_states"]


@pytest.fixture(scope="module")
def mcedge():
    return C.explore("MCEdge", progress=None)


def test_mcedge_every_state_every_edge(mcedge):
    conforms(mcedge, "MCEdge")


def test_children_in_module_order_disagree_with_the_spec(mcedge, monkeypatch):
    # The displacement search's children in plain module order: on one cable
    # edge the lower module goes first and then stands in the upper one's
    # way, so the model finds no cascade where the spec commits one.
    monkeypatch.setattr(search._Cascade, "child_key", lambda self, o, place: self.order[o])
    report = C.check(mcedge, "MCEdge", limit=3)
    assert not report.ok
    assert "CommitMove" in "\n".join(report.problems)


def test_a_broken_model_is_caught_with_a_readable_diff(mc2, monkeypatch):
    # Skip the IN_PROGRESS check of §3.3.2: start every committed move at once.
    monkeypatch.setattr(policy, "startable", lambda *args, **kw: True)
    report = C.check(mc2, "MC2", limit=3)
    assert not report.ok
    text = "\n".join(report.problems)
    assert "the model takes StartMove -> a state TLC does not have" in text
    assert "moveStarted: before" in text


def test_a_model_that_never_notifies_is_caught(mc2, monkeypatch):
    # The spec's notified is what the model's Notify events say was sent,
    # not derived from "done with notify": a completion that sends none differs.
    from tether.model.events import Notify

    def silent(*args, **kw):
        step = scheduler.complete_move(*args, **kw)
        return dataclasses.replace(step, events=tuple(e for e in step.events if not isinstance(e, Notify)))
    monkeypatch.setattr(C, "complete_move", silent)
    report = C.check(mc2, "MC2", limit=3)
    assert not report.ok
    assert "notified: before" in "\n".join(report.problems)


@pytest.fixture(scope="module")
def mcleave():
    return C.explore("MCLeave", progress=None)


def test_mcleave_every_state_every_edge(mcleave):
    conforms(mcleave, "MCLeave")
    assert any(a == "LeaveProcess" for edges in mcleave.edges.values() for a, _ in edges)
    assert any(a == "CancelRequest" for edges in mcleave.edges.values() for a, _ in edges)


def test_cancelling_a_committed_request_disagrees_with_the_spec(mcleave, monkeypatch):
    # The model letting a process withdraw a committed request: its move is
    # left without a request, which the spec never allows.
    real = scheduler.cancel_request

    def cancel_anything(state, rid, process, now):
        e = state.requests.get(rid)
        if e is not None and e.status in (scheduler.Status.COMMITTED, scheduler.Status.MOVING):
            e = dataclasses.replace(e, status=scheduler.Status.QUEUED)
            state = dataclasses.replace(state, requests={**state.requests, rid: e})
        return real(state, rid, process, now)

    monkeypatch.setattr(C, "cancel_request", cancel_anything)
    report = C.check(mcleave, "MCLeave", limit=3)
    assert not report.ok
    assert "the model takes CancelRequest -> a state TLC does not have" in "\n".join(report.problems)


def test_a_cancel_that_leaves_the_request_queued_disagrees_with_the_spec(mcleave, monkeypatch):
    real = scheduler.cancel_request

    def cancel_but_keep_queued(state, rid, process, now):
        step = real(state, rid, process, now)
        if not step.enabled:
            return step
        return dataclasses.replace(step, state=dataclasses.replace(step.state, modules=state.modules))

    monkeypatch.setattr(C, "cancel_request", cancel_but_keep_queued)
    report = C.check(mcleave, "MCLeave", limit=3)
    assert not report.ok


def test_an_acquire_taking_effect_after_its_process_left_disagrees_with_the_spec(mcleave, monkeypatch):
    # The model forgetting who has left: an acquire under way when its
    # process leaves still makes it the owner, for good.
    real = scheduler.complete_move

    def complete_forgetting(state, vid, now):
        step = real(dataclasses.replace(state, left=frozenset()), vid, now)
        return dataclasses.replace(step, state=dataclasses.replace(step.state, left=state.left))

    monkeypatch.setattr(C, "complete_move", complete_forgetting)
    report = C.check(mcleave, "MCLeave", limit=3)
    assert not report.ok
    assert "TLC has CompleteMove" in "\n".join(report.problems)


def test_values_as_tlc_prints_them():
    v = C.parse_value('[r1 |-> "new", r2 |-> <<1, -2>>, r3 |-> {"a", "b"}, r4 |-> TRUE, r5 |-> <<<<>>, <<>>>>]')
    assert v["r1"] == "new" and v["r2"] == (1, -2) and v["r3"] == frozenset({"a", "b"})
    assert v["r4"] is True and v["r5"] == ((), ())
    f = C.parse_value('(1 :> "x" @@ 2 :> "y")')
    assert f[1] == "x" and f[2] == "y"
    s = C.parse_state('/\\ precIndex = -1\n/\\ notified = {"r1"}')
    assert s == {"precIndex": -1, "notified": frozenset({"r1"})}


GRAPH = {}


class ModelWalk(RuleBasedStateMachine):
    """Random runs of the model; every step must be an edge of TLC's graph.
    Hypothesis shrinks a failing run to a minimal program."""

    def __init__(self):
        super().__init__()
        self.walker = C.Walker(GRAPH["MC2"])

    @rule(choice=st.integers(0, 50))
    def step(self, choice):
        options = self.walker.options()
        if options:
            self.walker.take(*options[choice % len(options)])

    @rule()
    def restart(self):  # always enabled, so the machine never runs out of rules
        self.walker.reset()


def test_random_model_runs_stay_on_tlc_edges(mc2):
    GRAPH["MC2"] = mc2
    ModelWalk.TestCase.settings = settings(max_examples=60, stateful_step_count=30, deadline=None,
                                           suppress_health_check=[HealthCheck.too_slow])
    ModelWalk.TestCase("runTest").runTest()


@pytest.mark.parametrize("settings", [pytest.param(engine.Settings(), id="offline"),
                                      pytest.param(engine.REALTIME, id="realtime")])
def test_the_deployed_policy_takes_only_tlc_edges(mc2, mcedge, settings):
    # Not every enabled action: the policy's own choices, with its memo kept
    # across cycles (and with the daemon's settings, searches left to be
    # answered late); each action it takes must be an edge of the graph.
    for graph in (mc2, mcedge):
        _, took = C.policy_runs(graph, settings, runs=60, depth=30, seed=3)
        assert took.get("CommitMove", 0) > 0 and took.get("StartMove", 0) > 0, took
    assert took.get("cascade", 0) > 0, took   # MCEdge: commits that displace a module, found by the policy


@pytest.mark.parametrize("name", ["MCPrec", "MCOwnDisplace", "MCRoute", "MCLowest"])
def test_precedence_and_owned_modules_every_state_every_edge(name):
    # MCPrec exercises the precedence clause of IN_PROGRESS (a later move
    # that parks on a committed move's way waits for it), MCOwnDisplace an
    # owned module in another's way, MCRoute the displacement search's
    # lowest path and its places by least disturbance (issue 15): each
    # rule's mutant of the model is caught here, every state and edge and
    # the deployed policy's runs.
    graph = C.explore(name, progress=None)
    conforms(graph, name)
    for settings in (engine.Settings(), engine.REALTIME):
        C.policy_runs(graph, settings, runs=60, depth=30, seed=3)


# --- conformance in time (Stepping) and with ageing (MCFair) ------------------------

@pytest.fixture(scope="module")
def mcprecstep():
    return C.explore("MCPrecStep", progress=None)


@pytest.fixture(scope="module")
def mcfair():
    return C.explore("MCFair", progress=None)


def test_states_after_moves_started_every_state_every_edge(mcprecstep):
    # Every state is looked at NOW seconds in, with each move in progress
    # started as long before as its module needs to have passed the cells
    # TLC's moveProgress says; the model's moving modules sweep the rest of
    # their paths from where kinematics puts them then.
    conforms(mcprecstep, "MCPrecStep")
    advanced = [s for s in mcprecstep.states.values() if any(k > 0 for k in s["moveProgress"])]
    assert advanced, "no state of MCPrecStep has a motion part-way"
    for settings in (engine.Settings(), engine.REALTIME):
        C.policy_runs(mcprecstep, settings, runs=60, depth=30, seed=3)


def test_a_remaining_path_from_the_wrong_time_disagrees_with_the_spec(mcprecstep, monkeypatch):
    # The rest of a move in progress taken at the clock's time, not at the
    # time since its start: at now = 0 with every start at 0 (conformance as
    # it was) the two agree; in time they do not.
    real = scheduler.remaining_path
    monkeypatch.setattr(scheduler, "remaining_path", lambda profile, path, t: real(profile, path, t + C.NOW / 2))
    report = C.check(mcprecstep, "MCPrecStep", limit=1)
    assert not report.ok


def test_the_grid_knows_no_place_between_cells():
    from tether.verify.grid import cell_of
    assert cell_of((2.0, 1.0000000000004)) == (2, 1)
    assert cell_of((1.9999999999996, 0.9999999999998)) == (2, 1)   # a rounding error short of it
    with pytest.raises(ValueError, match="no cell"):
        cell_of((2.0, 0.5))


def test_ageing_every_state_every_edge(mcfair):
    # requestAge is the model's count of passes of the oldest committable
    # request (RequestRecord.passed), and the spec's queueOrder its order of
    # sending; p1's requests are sent again and again (Reissue).
    conforms(mcfair, "MCFair")
    assert any(v > 0 for s in mcfair.states.values() for _, v in s["requestAge"].items), "no pass is ever counted"
    for settings in (engine.Settings(), engine.REALTIME):
        _, took = C.policy_runs(mcfair, settings, runs=60, depth=30, seed=3)
        assert took.get("CommitMove", 0) > 0, took


def test_a_model_that_ignores_ageing_disagrees_with_the_spec(mcfair, monkeypatch):
    monkeypatch.setattr(policy, "aged_first", lambda entry, oldest, patience: True)
    report = C.check(mcfair, "MCFair", limit=1)
    assert not report.ok
    assert "CommitMove" in report.problems[0]


def test_a_model_that_counts_no_passes_disagrees_with_the_spec(mcfair, monkeypatch):
    monkeypatch.setattr(policy, "passed_over", lambda state, rid: state)
    report = C.check(mcfair, "MCFair", limit=1)
    assert not report.ok
    assert "requestAge" in report.problems[0]
