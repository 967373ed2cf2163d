"""TLC judges the model's own runs on the spec's grid (MC2, fast slice)."""

from __future__ import annotations

import shutil

import pytest

from tether.verify import tracecheck as T

pytestmark = pytest.mark.skipif(shutil.which("java") is None, reason="TLC needs java")


@pytest.fixture(scope="module")
def mc2():
    _, setting, start = T.initial_model_state("MC2")
    return setting, T.model_runs(setting, start, runs=20, depth=25, seed=3)


def test_tlc_accepts_the_models_runs(mc2):
    _, traces = mc2
    result = T.check_traces("MC2", traces)
    assert result.result == "ok" and sum(len(t) for t in traces) > 100


def test_tlc_refuses_a_step_no_action_can_take(mc2):
    _, traces = mc2
    trace = list(max(traces, key=len))
    first = dict(trace[1])
    states = dict(first["requestState"])
    new = next(r for r, st in states.items() if st == "new" or st == "queued")
    states[new] = "done"   # a request done without ever being moved
    first["requestState"] = tuple(sorted(states.items()))
    trace[1] = tuple(first.items())
    with pytest.raises(T.TraceRejected, match="deadlock|Deadlock"):
        T.check_traces("MC2", [trace])


def test_state_text_is_tla():
    canon = (("precIndex", -1), ("notified", frozenset({"r1"})), ("movePath", (((0, 1), (2, 1)), ())),
             ("requestState", (("r1", "done"), ("r2", "new"))))
    assert T.state_text(canon) == ('[precIndex |-> -1, notified |-> {"r1"}, movePath |-> <<<<<<0, 1>>, '
                                   '<<2, 1>>>>, <<>>>>, requestState |-> [r1 |-> "done", r2 |-> "new"]]')
