"""The scheduler (§3) as a state machine, checked with code that shares nothing
with the contour kernel: shadows are plain rectangles computed here from
positions the kinematics give, sampled densely over time."""

from __future__ import annotations

import json
import math

import pytest

from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, initialize, invariant, precondition, rule

from tether.model.attributes import Attribute
from tether.model.engine import Engine, EngineError
from tether.model.kinematics import Profile, position_at
from tether.model.policy import PATIENCE
from tether.model.scenario import first_overlap, load_scenario
from tether.model.scheduler import ModuleState, State, Status, leave_process
from tether.model.search import find_commitment
from tether.runtime.cells import demo_world
from tether.model.tolerance import boxes_collide
from tether.model.world import Edge, Module, Request, Scenario, Workspace
from tether.model.replay import validate

PROFILE = Profile.from_pairs([[2000, 400], [1000, 800]])
TICK = 0.05
SAMPLE = 0.01


def shadow(m: Module, at, ws: Workspace):
    """Shadow rectangle straight from docs/design.md §1 (no tether.model code)."""
    cx, cy = at[0] - m.tool[0], at[1] - m.tool[1]
    c = ws.clearance
    x0, x1 = cx - m.size[0] / 2 - c, cx + m.size[0] / 2 + c
    y0, y1 = cy - m.size[1] / 2 - c, cy + m.size[1] / 2 + c
    if m.cable is Edge.SOUTH:
        y0 = 0.0
    elif m.cable is Edge.NORTH:
        y1 = ws.height
    elif m.cable is Edge.WEST:
        x0 = 0.0
    else:
        x1 = ws.width
    return (max(x0, 0), max(y0, 0), min(x1, ws.width), min(y1, ws.height))


def overlap(a, b) -> bool:
    """The one rule (tolerance.py): more than LENGTH deep in both directions."""
    return boxes_collide(a, b)


def positions(state: State, t: float) -> dict:
    out = {}
    for mid, u in state.modules.items():
        mv = state.moves.get(u.move) if u.move else None
        if mv is not None and mv.started is not None:
            out[mid] = position_at(PROFILE, mv.path, t - mv.started)
        else:
            out[mid] = u.at
    return out


def colliding(mods, state, t, ws):
    pos = positions(state, t)
    ids = sorted(pos)
    for i, a in enumerate(ids):
        for b in ids[i + 1:]:
            if overlap(shadow(mods[a], pos[a], ws), shadow(mods[b], pos[b], ws)):
                return (a, b)
    return None


WS = Workspace(900.0, 700.0, 1.0)


# A few fixed small cells (cables on all edges, ownership possible); requests random.
CELLS = [
    [Module("a", (100, 100), Edge.SOUTH, (150.0, 200.0)), Module("b", (100, 100), Edge.NORTH, (450.0, 500.0)),
     Module("c", (100, 100), Edge.EAST, (750.0, 250.0)), Module("d", (100, 100), Edge.WEST, (150.0, 550.0))],
    [Module("a", (100, 100), Edge.NORTH, (60.0, 600.0)), Module("b", (100, 100), Edge.NORTH, (170.0, 600.0)),
     Module("c", (100, 100), Edge.NORTH, (280.0, 600.0)), Module("d", (100, 100), Edge.SOUTH, (60.0, 150.0))],
    [Module("a", (120, 80), Edge.SOUTH, (300.0, 300.0), (10.0, 0.0)), Module("b", (80, 120), Edge.EAST, (800.0, 600.0)),
     Module("c", (100, 100), Edge.WEST, (100.0, 100.0))],
]
ATTRS = [a.value for a in Attribute]
PROCESSES = ["p1", "p2", "p3"]


class SchedulerMachine(RuleBasedStateMachine):
    @initialize(cell=st.sampled_from(range(len(CELLS))))
    def start(self, cell):
        mods = CELLS[cell]
        assert first_overlap([(m.id, m.shadow(WS), m.cable) for m in mods]) is None
        self.mods = {m.id: m for m in mods}
        self.scenario = Scenario(WS, tuple(mods), PROFILE)
        self.engine = Engine(self.scenario)   # the one driver of the actions, as the daemon's
        self.now = 0.0
        self.events = []
        self.incarnation = {}   # process -> how often it has left
        self.cycle()

    @property
    def state(self) -> State:
        return self.engine.state

    def take(self, out):
        self.events.extend(out.events)
        for e in out.retired:   # only finished requests leave the state
            assert e.status in (Status.DONE, Status.REJECTED, Status.CANCELLED), e
        return out

    def cycle(self):
        out = self.take(self.engine.cycle(self.now))
        for cmd in out.commands:   # commands start motions now
            mv = self.state.moves[cmd.move]
            assert mv.started == self.now and mv.path == cmd.path

    @rule(module=st.sampled_from(["a", "b", "c", "d", "a", "b", "c", "zz"]),
          fx=st.floats(0, 1), fy=st.floats(0, 1), outside=st.integers(0, 15),
          process=st.sampled_from(PROCESSES),
          attrs=st.lists(st.sampled_from(ATTRS + ["notify", "acquire", "release", "simple"] * 2 + ["bogus"]),
                         max_size=2, unique=True))
    def submit(self, module, fx, fy, outside, process, attrs):
        """A process asks for a move: mostly legal destinations, sometimes not."""
        w, h = self.mods[module].size if module in self.mods else (100, 100)
        x = round(w / 2 + fx * (WS.width - w))
        y = round(h / 2 + fy * (WS.height - h))
        if outside == 0:
            x += WS.width
        process = f"{process}.{self.incarnation.get(process, 0)}"   # a process that left comes back anew
        self.take(self.engine.submit(Request(process, module, (float(x), float(y)), tuple(attrs)), self.now))
        self.cycle()

    @rule(dt=st.floats(0.0, 3.0))
    def wait(self, dt):
        """Time passes: motions finish (environment) and the daemon cycles at every
        completion and every tick; shadows are checked at every sample in between."""
        end = self.now + dt
        while True:
            moving = [mv for mv in self.state.moves.values() if mv.started is not None]
            finish = min((mv.predicted_finish for mv in moving), default=math.inf)
            nxt = min(end, finish, self.now + TICK)
            t = self.now
            while t < nxt:
                t = min(nxt, t + SAMPLE)
                clash = colliding(self.mods, self.state, t, WS)
                assert clash is None, f"shadows of {clash} overlap at t={t}"
            self.now = nxt
            for mv in sorted(moving, key=lambda m: m.predicted_finish):
                if mv.predicted_finish <= self.now:
                    self.take(self.engine.completed(mv.module, mv.path[-1], mv.predicted_finish))
            self.cycle()
            if self.now >= end:
                break

    @precondition(lambda self: hasattr(self, "state"))
    @rule(pick=st.integers(0, 40), process=st.sampled_from(PROCESSES + ["owner"]))
    def cancel(self, pick, process):
        """A process withdraws a request (its own, or, refused, another's)."""
        open_ids = sorted(self.state.requests, key=lambda r: self.state.requests[r].seq)
        if not open_ids:
            return
        e = self.state.requests[open_ids[pick % len(open_ids)]]
        who = e.process if process == "owner" else f"{process}.{self.incarnation.get(process, 0)}"
        try:
            out = self.take(self.engine.cancel(e.id, who, self.now))
        except EngineError as refused:
            assert (who != e.process or e.status not in (Status.QUEUED, Status.PENDING)
                    or who in self.state.left), refused
            if who in self.state.left:
                assert "has left" in str(refused)
            elif e.status in (Status.COMMITTED, Status.MOVING) and who == e.process:
                assert "a committed move cannot be cancelled" in str(refused)
            return
        assert who == e.process and e.status in (Status.QUEUED, Status.PENDING)
        assert [(c.request, c.process) for c in out.events] == [(e.id, who)]
        assert e.id not in self.state.requests   # retired at once
        self.cycle()

    def teardown(self):
        """The whole run, as a trace, is a valid prefix for tether validate."""
        if hasattr(self, "engine"):
            events = [e.to_json() for e in self.events]
            verdict = validate(self.scenario, list(enumerate(events, start=1)))
            assert verdict.valid, verdict

    @precondition(lambda self: hasattr(self, "state"))
    @rule(process=st.sampled_from(PROCESSES))
    def leave(self, process):
        name = f"{process}.{self.incarnation.get(process, 0)}"
        self.take(self.engine.leave(name, self.now))
        assert not leave_process(self.state, name, self.now).enabled   # once gone, gone
        self.incarnation[process] = self.incarnation.get(process, 0) + 1
        self.cycle()

    # --- invariants (the spec's *Inv) -----------------------------------------

    @invariant()
    def no_shadows_overlap_now(self):
        if hasattr(self, "state"):
            assert colliding(self.mods, self.state, self.now, WS) is None

    @invariant()
    def moves_in_progress_never_collide(self):
        """Consistent planning state, part 1: the moves in progress, sampled to
        their ends, stay clear of each other and of the stationary modules."""
        if not hasattr(self, "state"):
            return
        moving = [mv for mv in self.state.moves.values() if mv.started is not None]
        if not moving:
            return
        horizon = max(mv.predicted_finish for mv in moving)
        t = self.now
        while t < horizon:
            t = min(horizon, t + 4 * SAMPLE)
            clash = colliding(self.mods, self.state, t, WS)
            assert clash is None, f"moves in progress collide ({clash}) at t={t}"

    @invariant()
    def some_committed_move_is_viable(self):
        """Consistent planning state, part 2 (§3.3): once the moves in progress end,
        some committed move is free (swept densely, rectangles)."""
        if not hasattr(self, "state"):
            return
        waiting = [mv for mv in self.state.moves.values() if mv.started is None]
        if not waiting:
            return
        rest = {}
        for mid, u in self.state.modules.items():
            mv = self.state.moves.get(u.move) if u.move else None
            rest[mid] = mv.path[-1] if (mv is not None and mv.started is not None) else u.at
        assert any(self._viable(mv, rest) for mv in waiting), waiting

    def _viable(self, move, rest) -> bool:
        m = self.mods[move.module]
        for p, q in zip(move.path, move.path[1:]):
            n = max(1, math.ceil(math.dist(p, q) / 2.0))
            for k in range(n + 1):
                at = (p[0] + (q[0] - p[0]) * k / n, p[1] + (q[1] - p[1]) * k / n)
                me = shadow(m, at, WS)
                for mid, pos in rest.items():
                    if mid != move.module and overlap(me, shadow(self.mods[mid], pos, WS)):
                        return False
        return True

    @invariant()
    def owned_modules_move_only_for_their_owner(self):
        if not hasattr(self, "state"):
            return
        for mv in self.state.moves.values():
            owner = self.state.modules[mv.module].owner
            if owner is not None:
                assert self.state.requests[mv.request].process == owner, (mv, owner)

    @invariant()
    def ownership_requests_take_effect_in_the_order_sent(self):
        """spec: OwnershipOrderInv. Checked with its own scan: no acquire or
        release is planned while an older one of its process for its module
        is still outstanding."""
        if not hasattr(self, "state"):
            return
        reqs = self.state.requests.values()
        def changes_owner(e):
            return bool({Attribute.ACQUIRE, Attribute.RELEASE} & e.attributes)
        for mv in self.state.moves.values():
            e = self.state.requests[mv.request]
            if e.module == mv.module and changes_owner(e):
                assert not [q for q in reqs if q.seq < e.seq and q.process == e.process and q.module == e.module
                            and changes_owner(q) and q.status in (Status.QUEUED, Status.COMMITTED, Status.MOVING)]

    @invariant()
    def a_process_that_left_owns_nothing_and_waits_for_nothing(self):
        """spec: LeftInv"""
        if not hasattr(self, "state"):
            return
        for u in self.state.modules.values():
            assert u.owner not in self.state.left
        for e in self.state.requests.values():
            if e.process in self.state.left:
                assert e.status not in (Status.PENDING, Status.QUEUED), e

    @invariant()
    def immediate_and_illegal_requests_never_queued(self):
        if not hasattr(self, "state"):
            return
        for e in self.state.requests.values():
            if e.status is Status.QUEUED:
                assert not e.has(Attribute.IMMEDIATE)
                assert e.module in self.mods and e.names == tuple(a.value for a in e.attributes) or \
                    set(e.names) == {a.value for a in e.attributes}
                assert self.mods[e.module].fits(WS, e.to)

    @invariant()
    def no_request_lost(self):
        """Every request is done, rejected with a reason, planned, or waiting
        in exactly one queue with an explanation once a cycle has judged it."""
        if not hasattr(self, "state"):
            return
        assert not self.state.inbox
        for e in self.state.requests.values():
            queues = [mid for mid, u in self.state.modules.items() if e.id in u.owner_queue or e.id in u.others_queue]
            if e.status is Status.QUEUED:
                assert queues == [e.module]
            else:
                assert queues == []
            if e.status is Status.REJECTED:
                assert e.reason
            if e.status in (Status.COMMITTED, Status.MOVING):
                assert self.state.modules[e.module].move in e.moves

    @invariant()
    def module_states_as_the_paper_defines(self):
        if not hasattr(self, "state"):
            return
        for mid in self.mods:
            s = self.state.module_state(mid)
            u = self.state.modules[mid]
            if s is ModuleState.IDLE:
                assert u.move is None and not self.state.serviceable(mid)


TestScheduler = SchedulerMachine.TestCase
TestScheduler.settings = settings(max_examples=120, stateful_step_count=30, deadline=None,
                                  suppress_health_check=[HealthCheck.too_slow])


def test_an_acquire_under_way_when_its_process_leaves_takes_no_effect():
    mods = (Module("m1", (100.0, 100.0), Edge.SOUTH, (100.0, 150.0)),)
    engine = Engine(Scenario(WS, mods, PROFILE))
    engine.submit(Request("p1", "m1", (400.0, 150.0), ("acquire",)), 0.0)
    engine.submit(Request("p1", "m1", (700.0, 150.0)), 0.0)
    engine.cycle(0.0)
    moving = [mv for mv in engine.state.moves.values() if mv.started is not None]
    assert [mv.request for mv in moving] == ["r1"]
    out = engine.leave("p1", 0.1)
    assert [e.to_json() for e in out.events] == [{"t": 0.1, "action": "Leave", "process": "p1"},
                                                {"t": 0.1, "action": "Cancel", "request": "r2", "process": "p1"}]
    assert [e.id for e in out.retired] == ["r2"]               # withdrawn, and out of the state
    out = engine.completed("m1", (400.0, 150.0), 1.0)
    assert engine.state.modules["m1"].owner is None
    assert [(e.id, e.status) for e in out.retired] == [("r1", Status.DONE)]
    with pytest.raises(EngineError, match="has left"):
        engine.submit(Request("p1", "m1", (200.0, 150.0)), 1.0)


def test_the_engine_refuses_impossible_completions():
    mods = (Module("m1", (100.0, 100.0), Edge.SOUTH, (100.0, 150.0)),)
    engine = Engine(Scenario(WS, mods, PROFILE))
    with pytest.raises(EngineError, match="not moving"):
        engine.completed("m1", (100.0, 150.0), 0.0)
    engine.submit(Request("p1", "m1", (400.0, 150.0)), 0.0)
    engine.cycle(0.0)
    with pytest.raises(EngineError, match="not at the end of its path"):
        engine.completed("m1", (300.0, 150.0), 1.0)
    assert engine.wake(0.0) == engine.state.moves["v1"].predicted_finish


def _demo() -> Scenario:
    """The demo cell (runtime/cells.py), read as a scenario file is."""
    return load_scenario(json.loads(json.dumps(demo_world())))


def test_the_commit_guard_refuses_a_cascade_that_displaces_anothers_module():
    """CommitMove's guard on its own (a trace replayed, a commitment handed
    in): the cascade that serves m1 by displacing m2 is committed while m2
    is idle and nobody's, and refused, naming the owner, once p1 owns m2.
    The search would never offer it then; the guard must not rely on that
    (found by make model-mutants: nothing else exercised this clause)."""
    sc = _demo()
    place = (850.0, 210.0)

    def after_m2_moves(attributes) -> tuple[Engine, float]:
        e = Engine(sc)
        e.submit(Request("p1", "m2", place, attributes), 0.0)
        [cmd] = e.cycle(0.0).commands
        t = e.state.moves[cmd.move].predicted_finish
        e.completed("m2", place, t)
        e.submit(Request("p2", "m1", place, ()), t)
        return e, t

    free, t = after_m2_moves(())
    rid = free.state.queued()[0].id
    cascade = find_commitment(free.state, free.geometry, rid, t)
    assert [mid for mid, _ in cascade.chain] == ["m2", "m1"]
    free.commit(rid, cascade, t)                          # m2 nobody's: the guard lets it through

    owned, t = after_m2_moves(("acquire",))
    assert owned.state.modules["m2"].owner == "p1"
    with pytest.raises(EngineError, match="owned by p1"):
        owned.commit(owned.state.queued()[0].id, cascade, t)


def test_a_move_in_progress_sweeps_only_what_is_left_of_its_path():
    """§3.2: a moving module takes up the rest of its path, not the whole. m2
    moves; m7's request crosses where m2 was at first: at the start m7 must
    wait (step 2), by 80% of m2's motion it starts at once (step 1), and the
    cycle then starts it (found by make model-mutants: sweeping the whole
    path of a moving module, always safe, was noticed by no check)."""
    sc = _demo()
    e = Engine(sc)
    e.submit(Request("p1", "m2", (690.0, 300.0), ()), 0.0)
    [cmd] = e.cycle(0.0).commands
    late = 0.8 * e.state.moves[cmd.move].predicted_finish
    e.submit(Request("p2", "m7", (910.0, 130.0), ()), 0.0)
    rid = e.state.queued()[0].id
    assert find_commitment(e.state, e.geometry, rid, 0.0).step == 2
    assert find_commitment(e.state, e.geometry, rid, late).step == 1
    started = [ev.module for ev in e.cycle(late).events if type(ev).__name__ == "Start"]
    assert started == ["m7"]


def test_an_oldest_request_passed_over_patience_times_is_served_next():
    """The policy's ageing: m1 has a far request, the oldest, and a stream
    of near ones that are always cheaper. The far one is passed over at
    most PATIENCE times, then served (found by make model-mutants: without
    ageing no check noticed the far request waiting as long as near ones
    kept coming)."""
    sc = _demo()
    e = Engine(sc)
    far = e.submit(Request("p1", "m1", (350.0, 600.0), ()), 0.0).events[0].request
    near = [(360.0, 160.0), (340.0, 150.0)]
    now, served = 0.0, []
    for k in range(3 * PATIENCE):
        while len(e.state.modules["m1"].others_queue) < 3:     # near ones always waiting
            e.submit(Request("p1", "m1", near[len(served) % 2], ()), now)
        out = e.cycle(now)
        for cmd in out.commands:
            mv = e.state.moves[cmd.move]
            now = mv.predicted_finish
            e.completed("m1", mv.path[-1], now)
            served.append(mv.request)
        if far in served:
            break
    assert far in served and served.index(far) <= PATIENCE, served
