"""`tether schedule`: a scenario's requests run to completion on the simulator.

All requests are submitted at time 0 in order; the reference model's
policy drives the kinematic simulator under a manual clock that jumps from
one event to the next (a completion, or the next control tick while
modules move), so a run is deterministic and much faster than real time.
The trace is the list of events of DESIGN.md §8; a last Quiesce event
lists the requests still waiting when nothing can progress any more.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

from tether.model.errors import InternalError
from tether.model.events import Event, Quiesce
from tether.model.planning import ContourGeometry
from tether.model.policy import CONTENTION_WEIGHT, PATIENCE, WINDOW, advance
from tether.model.scheduler import State, complete_move, initial_state, submit_request
from tether.model.world import Scenario
from tether.runtime.clock import ManualClock
from tether.runtime.controller import SimulatedController

TICK = 0.05          # s of simulated time between control cycles while modules move
# A run ends when nothing moves and nothing can be decided: with every move
# finite and some committed move always viable (§3.3), it does. The slowest
# profile in range (1 mm/s) across the largest platen waits 2e6 ticks; more
# than this many cycles is a bug, reported as one.
MAX_CYCLES = 10_000_000


@dataclass
class Run:
    """The outcome of one simulated run."""

    state: State
    events: list[Event]
    makespan: float
    cycles: int = 0          # control cycles run
    slowest: float = 0.0     # s of wall time of the slowest control cycle (a measurement, never compared)


def simulate(scenario: Scenario, tick: float = TICK, choose=None, window: int = WINDOW,
             patience: int = PATIENCE, weight: float = CONTENTION_WEIGHT) -> Run:
    """Run the scenario to quiescence. ``choose``, ``window``, ``patience``
    and ``weight``: the policy's choice across modules and within one, for
    experiments (see :func:`tether.model.policy.advance`)."""
    geo = ContourGeometry(scenario.workspace, {m.id: m for m in scenario.modules}, scenario.profile)
    clock = ManualClock()
    sim = SimulatedController({m.id: m.at for m in scenario.modules}, clock)
    state = initial_state(scenario)
    for mv in state.moves.values():  # motions under way at time 0
        sim.execute(mv.module, list(mv.path), scenario.profile)
    events: list[Event] = []
    for request in scenario.requests:
        step = submit_request(state, request, 0.0, geo.inside)
        if not step.enabled:  # e.g. a client's id clashing with a generated one
            step = submit_request(state, replace(request, id=None), 0.0, geo.inside)
        state = step.state
        events.extend(step.events)
    makespan = slowest = 0.0
    cycles = 0
    memo: dict = {}
    while True:
        now = clock.now()
        for done in sim.poll_completed():
            vid = state.units[done.module_id].move
            step = complete_move(state, vid, done.t)
            state = step.state
            events.extend(step.events)
            makespan = max(makespan, done.t)
        began = time.perf_counter()
        step = advance(state, geo, now, memo=memo, choose=choose, window=window, patience=patience, weight=weight)
        slowest = max(slowest, time.perf_counter() - began)
        cycles += 1
        state = step.state
        events.extend(step.events)
        for cmd in step.commands:
            sim.execute(cmd.module, list(cmd.path), scenario.profile)
        moving = [mv for mv in state.moves.values() if mv.started is not None]
        if not moving:
            if not step.events and not step.commands:
                break
            continue
        finish = min(mv.predicted_finish for mv in moving)
        nxt = min(finish, now + tick) if _anything_waits(state) else finish
        if cycles >= MAX_CYCLES:
            raise InternalError(f"the run did not come to rest after {cycles} control cycles (t = {now:g} s): "
                                "a consistent planning state always has a viable committed move (§3.3)")
        clock.set(max(nxt, now))
    waiting = tuple((e.id, e.reason or "waiting") for e in state.queued())
    events.append(Quiesce(clock.now(), waiting))
    return Run(state, events, makespan, cycles, slowest)


def _anything_waits(state: State) -> bool:
    """Ticks matter only to committed moves waiting to start: their IN_PROGRESS
    world shrinks as moving modules advance. A blocked request's verdict
    depends on the STATIC world only, which changes only with an action."""
    return any(mv.started is None for mv in state.moves.values())


def schedule_answer(scenario: Scenario) -> list[dict]:
    return [e.to_json() for e in simulate(scenario).events]
