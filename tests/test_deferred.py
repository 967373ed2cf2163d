"""The daemon's decision procedure: searches left to the caller, a bounded cycle.

With ``REALTIME`` settings (model/engine.py) a control cycle runs steps 1
and 2 of §3.3.1 only, leaves every displacement search to its caller
(``Engine.searches``; the daemon runs them on a worker thread), asks at
most two questions afresh and makes one commit per cycle. What it must
still be:

- **Safe and live**: the soak's worlds under the realtime policy validate
  whole, Quiesce included (every request still waiting really cannot be
  committed then), with no overlap of shadows (soak.check).
- **Exact**: an answer computed in an older world (the state the search was
  asked in) and handed back later is used only when it is the answer a
  search in the world of the moment would give. Checked here against a
  fresh search (no memo) after every cycle, with answers coming back late,
  out of order or not at all, on cells of 8 and 32 modules kept fed with
  requests; the last test shows the check fails for a memo that confirms a
  late answer for the world it came back in instead of the one it was
  asked in.
- **Fair under the budget**: a module whose requests need more questions
  than the budget gets its turn (the next cycle begins with it).
"""

from __future__ import annotations

import json
import random

import pytest

from bench.workloads import cell
from tether.model import search as search_module
from tether.model.engine import REALTIME, Engine, Settings
from tether.model.errors import TetherError
from tether.model.geometry import ContourGeometry
from tether.model.scenario import load_scenario
from tether.model.search import Blocked, Commitment, _find, search
from tether.model.world import Request
from tether.runtime.clock import ManualClock
from tether.runtime.drivers.simulated import SimulatedController
from tether.runtime.soak import soak

TICK = 0.01


def test_the_realtime_policy_on_the_soaks_worlds():
    """`make soak --policy realtime` in small: nothing fails."""
    report = soak(0, seed=5000, worlds=200, policies=("realtime",))
    assert report.worlds == 200 and not report.failures, report.failures[:3]


def _confirmed(engine: Engine) -> dict:
    """The memo's answers that a cycle would use now (not 'searching')."""
    book = engine.memo.get(search_module._ANSWERS)
    if book is None:
        return {}
    out = {}
    for e in engine.state.queued():
        hit = book.get(engine.state, engine.geometry, e)
        if hit is not None and not (isinstance(hit, Blocked) and hit.searching):
            out[e.id] = hit
    return out


def _same(a, b) -> bool:
    if isinstance(a, Commitment) and isinstance(b, Commitment):
        return a.chain == b.chain and a.start_now == b.start_now
    return isinstance(a, Blocked) and isinstance(b, Blocked) and (a.reason, a.blockers) == (b.reason, b.blockers)


def late_answers(n: int, seed: int, cycles: int, settings: Settings = REALTIME) -> str | None:
    """Drive the engine on a fed cell; answers come back 0-3 cycles late, in
    any order, some never. After every cycle each confirmed answer must be a
    fresh search's. The first difference, or None."""
    sc = load_scenario(json.loads(json.dumps(cell(n, seed, moving_share=0.4))))
    engine = Engine(sc, settings)
    worker, fresh = ContourGeometry.of(sc), ContourGeometry.of(sc)
    rng = random.Random(seed)
    clock = ManualClock()
    sim = SimulatedController({m.id: m.at for m in sc.modules}, clock)
    for mv in engine.state.moves.values():
        sim.execute(mv.module, list(mv.path), sc.profile)
    ids = [m.id for m in sc.modules]
    ws = sc.workspace
    pending: list[tuple[int, object]] = []     # (cycle it comes back, Found)
    served = 0
    for k in range(cycles):
        now = clock.now()
        for c in sim.poll_completed():
            engine.completed(c.module_id, c.at, c.t)
            served += 1
        for _ in range(3 * n - len(engine.requests)):
            to = (rng.uniform(0.05, 0.95) * ws.width, rng.uniform(0.05, 0.95) * ws.height)
            engine.submit(Request(rng.choice(("p1", "p2")), rng.choice(ids), to,
                                  rng.choice(((), (), ("notify",), ("acquire",), ("release",)))), now)
        due = [f for when, f in pending if when <= k]
        pending = [(when, f) for when, f in pending if when > k]
        rng.shuffle(due)
        for f in due:
            engine.answer(f)
        try:
            out = engine.cycle(now)
        except TetherError as refused:   # the commit's guard refused what the memo offered
            return f"cell {seed}, cycle {k}: {type(refused).__name__}: {refused}"
        for cmd in out.commands:
            sim.execute(cmd.module, list(cmd.path), sc.profile, start=now)
        for rid, kept in _confirmed(engine).items():
            want = _find(engine.state, fresh, rid, now)
            if not _same(kept, want):
                return f"cell {seed}, cycle {k}, {rid}: kept {kept} but a fresh search says {want}"
        for job in engine.searches():
            if rng.random() < 0.1:
                continue            # lost: the request must be asked again, not wait for ever
            pending.append((k + rng.randrange(4), search(job, worker)))
        clock.advance(TICK)
    return None if served else f"cell {seed}: nothing was served in {cycles} cycles"


@pytest.mark.parametrize("n,seeds,cycles", [(8, range(0, 12), 400), (32, range(0, 3), 250)])
def test_late_answers_are_used_only_where_a_fresh_search_agrees(n, seeds, cycles):
    for seed in seeds:
        why = late_answers(n, seed, cycles)
        assert why is None, why


def test_the_check_finds_a_late_answer_kept_for_the_wrong_world(monkeypatch):
    # The deliberately wrong hand-back: a late answer is filed under the world
    # it came back in, not the one it was asked in.
    def careless(memo, state, found):
        book = memo[search_module._ANSWERS]
        if book.out.get(found.job.rid) is not found.job:
            return False
        del book.out[found.job.rid]
        e = state.requests.get(found.job.rid)
        if e is None or e.seq != found.job.seq:
            return False
        book.put(state, e, found.result, found.scope)
        return True
    monkeypatch.setattr("tether.model.engine.answered", careless)
    found = [why for seed in range(12) if (why := late_answers(8, seed, 400))]
    assert found, "an answer kept for the wrong world went unnoticed"


def test_every_module_gets_its_turn_under_the_budget():
    """Budget 0: no question is asked afresh except for the module whose turn
    it is. Every module's requests are served all the same, in turn."""
    sc = load_scenario(json.loads(json.dumps(cell(8, 3, moving_share=0.0))))
    engine = Engine(sc, Settings(defer=True, budget=0))
    clock = ManualClock()
    sim = SimulatedController({m.id: m.at for m in sc.modules}, clock)
    for m in sc.modules:   # one short move each
        engine.submit(Request("p", m.id, (m.at[0] + 0.5, m.at[1] + 0.5), ()), 0.0)
    done = set()
    for _ in range(2000):
        now = clock.now()
        for c in sim.poll_completed():
            engine.completed(c.module_id, c.at, c.t)
            done.add(c.module_id)
        out = engine.cycle(now)
        for cmd in out.commands:
            sim.execute(cmd.module, list(cmd.path), sc.profile, start=now)
        engine.answer_searches()
        if len(done) == len(sc.modules):
            break
        clock.advance(TICK)
    assert done == {m.id for m in sc.modules}


def test_a_module_waits_for_its_oldest_requests_search_before_a_younger_goes_first():
    """Ageing counts the passes of a module's oldest request that could be
    committed (the spec's OldestAvailable), so while that request's
    displacement search is out the module commits nothing: a younger one
    going first then is counted as a pass of the oldest once its answer is
    in (found by make model-mutants: without the wait the pass went
    uncounted, and the younger request looked like the oldest)."""
    doc = {"workspace": {"width": 700, "height": 600, "clearance": 0},
           "profile": [[2000, 400], [1000, 800]], "requests": [],
           "modules": [{"id": "m1", "size": [100, 100], "cable": "south", "at": [100, 150]},
                       {"id": "m2", "size": [100, 100], "cable": "south", "at": [500, 150]}]}
    engine = Engine(load_scenario(doc), REALTIME)
    engine.submit(Request("p1", "m1", (500.0, 150.0), (), id="far"), 0.0)    # where m2 stands: m2 must go
    engine.submit(Request("p1", "m1", (250.0, 150.0), (), id="near"), 0.0)   # free, and m1 could start now
    out = engine.cycle(0.0)
    assert not [e for e in out.events if type(e).__name__ == "Commit"], out.events
    assert engine.asking(), "the far request's displacement search is not out"
    engine.answer_searches()
    commits = [e for e in engine.cycle(TICK).events if type(e).__name__ == "Commit"]
    assert commits, "nothing committed once the answer was in"
    passed = engine.state.requests["far"].passed
    assert passed == (1 if commits[-1].request == "near" else 0), (commits, passed)
