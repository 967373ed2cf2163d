"""`tether schedule`: a scenario's requests run to completion on the simulator.

All requests are submitted at time 0 in order; the reference model's
policy drives the kinematic simulator under a manual clock that jumps from
one event to the next (a completion, or the next control tick while
modules move), so a run is deterministic and much faster than real time.
The trace is the list of events of docs/design.md §8; a last Quiesce event
lists the requests still waiting when nothing can progress any more.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from tether.model.engine import Engine, Output, Settings
from tether.model.errors import InternalError
from tether.model.events import Event
from tether.model.scheduler import RequestRecord, State
from tether.model.world import Scenario
from tether.runtime.clock import ManualClock
from tether.runtime.drivers.simulated import SimulatedController

TICK = Settings().tick   # s of simulated time between control cycles while a committed move waits
# A run ends when nothing moves and nothing can be decided: with every move
# finite and some committed move always viable (§3.3), it does. The slowest
# profile in range (1 mm/s) across the largest platen waits 2e6 ticks; more
# than this many cycles is a bug, reported as one.
MAX_CYCLES = 10_000_000


@dataclass
class Run:
    """The outcome of one simulated run."""

    state: State                 # the engine's state at the end (open requests only)
    events: list[Event]
    makespan: float
    cycles: int = 0              # control cycles run
    slowest: float = 0.0         # s of wall time of the slowest control cycle (a measurement, never compared)
    requests: dict[str, RequestRecord] = field(default_factory=dict)   # every request's last record, by id


def simulate(scenario: Scenario, settings: Settings = Settings()) -> Run:
    """Run the scenario to quiescence on the simulator, driving the engine."""
    engine = Engine(scenario, settings)
    clock = ManualClock()
    sim = SimulatedController({m.id: m.at for m in scenario.modules}, clock)
    for mv in engine.state.moves.values():  # motions under way at time 0
        sim.execute(mv.module, list(mv.path), scenario.profile)
    events: list[Event] = []
    finished: dict[str, RequestRecord] = {}

    def record(out: Output) -> Output:
        events.extend(out.events)
        finished.update((e.id, e) for e in out.retired)
        return out

    for request in scenario.requests:
        record(engine.submit(request, 0.0))
    makespan = slowest = 0.0
    cycles = 0
    while True:
        now = clock.now()
        for done in sim.poll_completed():
            record(engine.completed(done.module_id, done.at, done.t))
            makespan = max(makespan, done.t)
        began = time.perf_counter()
        out = record(engine.cycle(now))
        slowest = max(slowest, time.perf_counter() - began)
        cycles += 1
        for cmd in out.commands:
            sim.execute(cmd.module, list(cmd.path), scenario.profile)
        answered = engine.answer_searches()   # left to the driver (Settings.defer): answered at once, here
        nxt = engine.wake(now)
        if nxt is None or answered:
            if not out.events and not out.commands and not answered:
                break
            continue
        if cycles >= MAX_CYCLES:
            raise InternalError(f"the run did not come to rest after {cycles} control cycles (t = {now:g} s): "
                                "a consistent planning state always has a viable committed move (§3.3)")
        clock.set(nxt)
    events.append(engine.quiesce(clock.now()))
    return Run(engine.state, events, makespan, cycles, slowest, {**finished, **engine.requests})


def schedule_answer(scenario: Scenario, settings: Settings = Settings()) -> list[dict]:
    return [e.to_json() for e in simulate(scenario, settings).events]
