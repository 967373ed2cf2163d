"""The engine's memo changes no decision: the memoised engine against the
unmemoised decision procedure (``Settings(memo=False)``), side by side.

The memo (model/search.py ``Answers``, with the geometry's ``Scope``;
model/policy.py's start witnesses) keeps answers across control cycles and
confirms them for a new world when nothing they depend on changed. Both
engines get the same inputs (requests, cancellations, completions, time);
after every input their outputs (events and commands) and their whole
states (every request's status, what it waits for and why, its ageing)
must be equal. Worlds: the soak's generator at up to 8 modules (real
coordinates, modules touching within a hair, every attribute, ownership,
illegal requests, ids given again), and cells of 32 modules kept fed with
requests to random destinations (bench/cycle.py's load), most of them
blocked. The clock jumps to the engine's next wake, 10 ms at most while a
committed move waits. The last test shows the comparison can fail: with
a memo that ignores what changed it finds a difference.
"""

from __future__ import annotations

import json
import random

import pytest

from bench.workloads import cell
from tether.model import search
from tether.model.cspace import Obstacle, Stand, Sweep, reach
from tether.model.engine import Engine, Output, Settings
from tether.model.errors import TetherError
from tether.model.geometry import ContourGeometry, Scope
from tether.model.scenario import load_scenario
from tether.model.world import Request
from tether.runtime.clock import ManualClock
from tether.runtime.drivers.simulated import SimulatedController
from tether.runtime.worlds import RandomSource, world

TICK = 0.01   # s: the daemon's tick, while a committed move waits for moving modules


def out(o: Output) -> tuple:
    return [e.to_json() for e in o.events], o.commands, [e.id for e in o.retired]


def lockstep(doc: dict, seed: int, cycles: int, backlog: int = 0) -> str | None:
    """Run the two engines side by side; the first difference, or None.

    ``backlog``: open requests per module kept, topped up with requests to
    random destinations after every cycle (some acquire or release their
    module); now and then a request is cancelled or a process leaves."""
    sc = load_scenario(json.loads(json.dumps(doc)))
    a = Engine(sc, Settings(tick=TICK))
    b = Engine(sc, Settings(tick=TICK, memo=False))
    rng = random.Random(seed)
    clock = ManualClock()
    sim = SimulatedController({m.id: m.at for m in sc.modules}, clock)
    for mv in a.state.moves.values():
        sim.execute(mv.module, list(mv.path), sc.profile)
    ids = [m.id for m in sc.modules]
    processes = ["p1", "p2", "p3"]
    ws = sc.workspace
    n = 0

    def both(call, *args) -> str | None:
        try:
            oa = out(getattr(a, call)(*args))
        except TetherError as refused:   # EngineError, or the policy's InternalError
            oa = ("refused", f"{type(refused).__name__}: {refused}")
        try:
            ob = out(getattr(b, call)(*args))
        except TetherError as refused:
            ob = ("refused", f"{type(refused).__name__}: {refused}")
        if oa != ob:
            return f"{call}{args}: {oa} != {ob}"
        if a.state != b.state:
            differ = [f"{e} != {b.state.requests.get(rid)}" for rid, e in a.state.requests.items()
                      if b.state.requests.get(rid) != e]
            return f"after {call}{args} the states differ: {differ[:1] or 'modules or moves'}"
        if oa[0] != "refused":
            for cmd in oa[1]:
                sim.execute(cmd.module, list(cmd.path), sc.profile, start=clock.now())
        return None

    for r in sc.requests:
        if (why := both("submit", r, 0.0)) is not None:
            return why
    for k in range(cycles):
        now = clock.now()
        for c in sim.poll_completed():
            if (why := both("completed", c.module_id, c.at, c.t)) is not None:
                return f"cycle {k}: {why}"
        if (why := both("cycle", now)) is not None:
            return f"cycle {k}: {why}"
        for _ in range(backlog * len(ids) - len(a.requests)):
            n += 1
            to = (rng.uniform(0.05, 0.95) * ws.width, rng.uniform(0.05, 0.95) * ws.height)
            attributes = rng.choice(((), (), ("notify",), ("non_disturbing",), ("acquire",), ("release",)))
            req = Request(rng.choice(processes), rng.choice(ids), to, attributes, id=f"c{n % 7}")
            if (why := both("submit", req, now)) is not None:
                return f"cycle {k}: {why}"
        if backlog and rng.random() < 0.05:
            queued = a.state.queued()
            if queued:
                e = rng.choice(queued)
                if (why := both("cancel", e.id, e.process, now)) is not None:
                    return f"cycle {k}: {why}"
        if backlog and rng.random() < 0.01:   # a process leaves (what it owned is released); another comes
            j = rng.randrange(len(processes))
            if (why := both("leave", processes[j], now)) is not None:
                return f"cycle {k}: {why}"
            processes[j] += "+"
        nxt = a.wake(now)
        if nxt is None:        # nothing moves: only new requests can change anything
            if not backlog:
                break
            nxt = now + 10 * TICK
        clock.set(max(nxt, now))
    if a.quiesce(clock.now()) != b.quiesce(clock.now()):
        return "the Quiesce events differ"
    return None


@pytest.mark.parametrize("chunk", range(4))
def test_the_memo_decides_as_the_search_does_on_small_worlds(chunk):
    # 200 worlds of the soak's generator, up to 8 modules, in four chunks.
    for seed in range(chunk * 50, chunk * 50 + 50):
        doc = world(RandomSource(70_000 + seed), modules=(8, 8), requests=(8, 24))
        why = lockstep(doc, seed, cycles=250, backlog=2 if seed % 2 else 0)
        assert why is None, f"world {70_000 + seed}: {why}"


@pytest.mark.parametrize("chunk", range(3))
def test_the_memo_decides_as_the_search_does_on_32_modules(chunk):
    # 30 cells of 32 modules, 2 open requests per module to random places.
    for seed in range(chunk * 10, chunk * 10 + 10):
        why = lockstep(cell(32, seed, moving_share=0.4), seed, cycles=40, backlog=2)
        assert why is None, f"cell {seed}: {why}"


def test_the_comparison_finds_a_memo_that_ignores_what_changed(monkeypatch):
    # The deliberately wrong fingerprint: an answer is confirmed whatever
    # changed since it was found. The comparison must catch it.
    def blind(self, state, geo, e):
        entry = self.entries.get(e.id)
        return entry.result if entry is not None and entry.seq == e.seq else None
    monkeypatch.setattr(search.Answers, "get", blind)
    found = [why for seed in range(10) if (why := lockstep(cell(8, seed, moving_share=0.4), seed, 300, 3))]
    assert found, "a memo blind to change went unnoticed"


# --- the law the memo relies on: an answer depends on its scope only ------------------

def _trial_world(seed: int):
    rng = random.Random(seed)
    sc = load_scenario(json.loads(json.dumps(cell(rng.choice((6, 10, 16)), seed, moving_share=0.0))))
    geo = ContourGeometry.of(sc)
    where = {m.id: Stand(m.at) for m in sc.modules}
    return rng, sc, geo, where


def _elsewhere(rng, sc, geo, scope, mid):
    """A random place for ``mid`` whose notch meets none of the scope's
    stretches, or None; half the time the one of many whose notch comes
    nearest to a stretch (where a scope noted too narrow would show)."""
    ws = sc.workspace
    places = [p for p in ((rng.uniform(0, ws.width), rng.uniform(0, ws.height)) for _ in range(60))
              if geo.inside(mid, p) and not geo.depends(scope, mid, p)]
    if not places:
        return None
    if rng.random() < 0.5:
        return rng.choice(places)

    def gap(p):
        ob = Obstacle(geo.modules[mid], Stand(p))
        return min(max(a - hi, lo - b) for planner, stretches in scope.stretches.items() if planner != mid
                   for lo, hi in [reach(geo._view(planner, {}), ob)] for a, b in stretches)
    return min(places, key=gap)


@pytest.mark.parametrize("chunk", range(3))
def test_a_displacement_depends_on_nothing_outside_its_scope(chunk):
    # The memo's law, asked directly: move (or add, or take away) a module
    # whose notch meets none of the stretches a displacement noted, and the
    # answer stays the same to the last bit.
    checked = 0
    for seed in range(chunk * 100, chunk * 100 + 100):
        rng, sc, geo, where = _trial_world(seed)
        ids = list(where)
        o = rng.choice(ids)
        fixed = {k: v for k, v in where.items() if k != o and rng.random() < 0.5}
        ws = sc.workspace   # paths to keep clear, often long, so that some modules have no place at all
        clear = [(m, Sweep((where[m].at, (rng.uniform(0, ws.width), rng.uniform(0, ws.height)))))
                 for m in rng.sample(ids, min(len(ids), rng.choice((0, 1, 2, 4, 6))))]
        world = {k: v for k, v in where.items() if k != o}
        scope = Scope()
        answer = geo.scoped(scope).displacement(o, where[o].at, world, clear, fixed)
        for _ in range(5):
            y = rng.choice([k for k in ids if k != o])
            p = _elsewhere(rng, sc, geo, scope, y)
            if p is None or geo.depends(scope, y, where[y].at):
                continue
            moved = {**world, y: Stand(p)}
            fixed2 = {**fixed, y: Stand(p)} if rng.random() < 0.5 else {k: v for k, v in fixed.items() if k != y}
            again = ContourGeometry(geo.workspace, geo.modules, geo.profile).displacement(o, where[o].at, moved,
                                                                                         clear, fixed2)
            assert again == answer, (seed, o, y, p)
            checked += 1
    assert checked > 100


@pytest.mark.parametrize("chunk", range(2))
def test_a_plan_depends_on_nothing_outside_its_scope(chunk):
    checked = 0
    for seed in range(chunk * 150, chunk * 150 + 150):
        rng, sc, geo, where = _trial_world(seed)
        ids = list(where)
        m = rng.choice(ids)
        world = {k: v for k, v in where.items() if k != m and rng.random() < 0.8}
        goal = (rng.uniform(0, sc.workspace.width), rng.uniform(0, sc.workspace.height))
        if not geo.inside(m, goal):
            continue
        scope = Scope()
        scoped = geo.scoped(scope)
        answer = scoped.plan(m, where[m].at, goal, world)
        path = answer.path or (where[m].at, goal)
        hit = scoped.hits(m, path, world)
        free = scoped.path_free(m, path, world)
        for _ in range(5):
            y = rng.choice([k for k in ids if k != m])
            p = _elsewhere(rng, sc, geo, scope, y)
            if p is None or (y in world and geo.depends(scope, y, world[y].at)):
                continue
            moved = {**world, y: Stand(p)} if rng.random() < 0.7 else {k: v for k, v in world.items() if k != y}
            fresh = ContourGeometry(geo.workspace, geo.modules, geo.profile)
            assert fresh.plan(m, where[m].at, goal, moved) == answer, (seed, m, y, p)
            assert fresh.hits(m, path, moved) == hit and fresh.path_free(m, path, moved) == free, (seed, m, y, p)
            checked += 1
    assert checked > 100
