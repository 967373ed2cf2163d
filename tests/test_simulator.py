"""The kinematic simulator behind the controller seam, on a manual clock.

Positions must be exactly what tether.model.kinematics says for the time on
the clock; every motion must end exactly once, at its kinematic time.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, invariant, rule

from tether.model import kinematics as kin
from tether.model.errors import TetherError
from tether.model.kinematics import Profile
from tether.runtime.clock import ClockError, ManualClock, MonotonicClock
from tether.runtime.drivers.controller import (BadPathError, Completion, Controller, ControllerError,
                                               ModuleMovingError, UnknownModuleError)
from tether.runtime.drivers.simulated import SimulatedController

PROFILE = Profile.from_pairs([[2000, 400], [1000, 800]])
PATH = [(200.0, 300.0), (600.0, 300.0), (600.0, 500.0)]


def make(**extra):
    clock = ManualClock()
    sim = SimulatedController({"m1": (200.0, 300.0), "m2": (900.0, 700.0), **extra}, clock)
    return clock, sim


def test_is_a_controller():
    _, sim = make()
    controller: Controller = sim  # the Protocol is structural; this is the static check
    assert set(controller.positions()) == {"m1", "m2"}


def test_path_follows_kinematics():
    clock, sim = make()
    sim.execute("m1", PATH, PROFILE)
    total = kin.path_time(PROFILE, PATH)
    for fraction in (0.0, 0.1, 0.25, 0.5, 0.8, 0.99):
        clock.set(fraction * total)
        assert sim.position("m1") == kin.position_at(PROFILE, PATH, fraction * total)
        assert sim.moving("m1")
        assert sim.position("m2") == (900.0, 700.0) and not sim.moving("m2")
    clock.set(total)
    assert sim.position("m1") == PATH[-1] and not sim.moving("m1")


def test_completion_reported_once_with_kinematic_time():
    clock, sim = make()
    sim.execute("m1", PATH, PROFILE)
    total = kin.path_time(PROFILE, PATH)
    clock.set(total / 2)
    assert sim.poll_completed() == []
    clock.set(total + 5.0)  # poll late: the finish time is still the kinematic one
    assert sim.poll_completed() == [Completion("m1", PATH[-1], total)]
    assert sim.poll_completed() == []
    clock.advance(1.0)
    assert sim.poll_completed() == []


def test_completions_in_finish_order():
    clock, sim = make()
    clock.set(10.0)
    long_path, short_path = PATH, [(900.0, 700.0), (950.0, 700.0)]
    sim.execute("m1", long_path, PROFILE)
    sim.execute("m2", short_path, PROFILE)
    clock.advance(100.0)
    ended = sim.poll_completed()
    assert [c.module_id for c in ended] == ["m2", "m1"]
    assert ended[0].t == pytest.approx(10.0 + kin.path_time(PROFILE, short_path))


def test_new_path_after_finish_before_poll_keeps_the_completion():
    clock, sim = make()
    sim.execute("m1", PATH, PROFILE)
    first = kin.path_time(PROFILE, PATH)
    clock.set(first + 1.0)
    back = list(reversed(PATH))
    sim.execute("m1", back, PROFILE)
    clock.advance(100.0)
    assert sim.poll_completed() == [
        Completion("m1", PATH[-1], first),
        Completion("m1", back[-1], first + 1.0 + kin.path_time(PROFILE, back)),
    ]


def test_stop_freezes_position():
    clock, sim = make()
    sim.execute("m1", PATH, PROFILE)
    clock.set(0.3)
    expected = kin.position_at(PROFILE, PATH, 0.3)
    sim.stop("m1")
    assert not sim.moving("m1")
    clock.advance(10.0)
    assert sim.position("m1") == expected
    assert sim.poll_completed() == [Completion("m1", expected, 0.3, stopped=True)]
    sim.execute("m1", [expected, (200.0, 300.0)], PROFILE)  # it can go on from there
    assert sim.moving("m1")


def test_stop_all_and_stop_after_finish():
    clock, sim = make()
    sim.execute("m1", PATH, PROFILE)
    sim.execute("m2", [(900.0, 700.0), (905.0, 700.0)], PROFILE)
    short = kin.path_time(PROFILE, [(900.0, 700.0), (905.0, 700.0)])
    clock.set(0.5)
    assert short < 0.5
    sim.stop()
    ended = sim.poll_completed()
    assert ended == [
        Completion("m2", (905.0, 700.0), short),  # had finished already: not a stop
        Completion("m1", kin.position_at(PROFILE, PATH, 0.5), 0.5, stopped=True),
    ]
    sim.stop()  # nothing moving: a no-op
    sim.stop("m1")
    assert sim.poll_completed() == []


def test_bad_calls_refused():
    clock, sim = make()
    with pytest.raises(UnknownModuleError):
        sim.execute("m9", [(0, 0), (1, 1)], PROFILE)
    for call in (sim.position, sim.moving, sim.stop):
        with pytest.raises(UnknownModuleError):
            call("m9")
    with pytest.raises(BadPathError):
        sim.execute("m1", [], PROFILE)
    with pytest.raises(BadPathError):
        sim.execute("m1", [(201.0, 300.0), (600.0, 300.0)], PROFILE)
    for bad in ([(200.0, 300.0), (math.nan, 0.0)], [(200.0, 300.0), (1.0,)], [(200.0, 300.0), "xy"]):
        with pytest.raises(BadPathError):
            sim.execute("m1", bad, PROFILE)
    with pytest.raises(ControllerError):
        sim.execute("m1", PATH, [[2000, 400]])
    sim.execute("m1", PATH, PROFILE)
    clock.advance(0.1)
    with pytest.raises(ModuleMovingError):
        sim.execute("m1", [sim.position("m1"), (0.0, 0.0)], PROFILE)
    assert sim.poll_completed() == []  # refusals leave no trace
    for error in (UnknownModuleError, ModuleMovingError, BadPathError):
        assert issubclass(error, ControllerError) and issubclass(error, TetherError)


def test_one_point_path_completes_at_once():
    clock, sim = make()
    clock.set(2.0)
    sim.execute("m1", [(200.0, 300.0)], PROFILE)
    assert sim.poll_completed() == [Completion("m1", (200.0, 300.0), 2.0)]


def test_bad_initial_positions_refused():
    with pytest.raises(BadPathError):
        SimulatedController({"m1": (math.inf, 0.0)}, ManualClock())


# --------------------------------------------------------------------------
# Hypothesis: random commands against the kinematics as the oracle

points = st.tuples(st.floats(0.0, 1000.0), st.floats(0.0, 1000.0))


class SimulatorMachine(RuleBasedStateMachine):
    """Model: per module, (path, start) or a rest position, plus expected completions."""

    def __init__(self) -> None:
        super().__init__()
        self.clock = ManualClock()
        self.rest = {"a": (100.0, 100.0), "b": (500.0, 500.0)}
        self.sim = SimulatedController(dict(self.rest), self.clock)
        self.moves: dict[str, tuple[list, float]] = {}
        self.expected: list[Completion] = []

    def _finish(self, m):
        path, start = self.moves[m]
        return start + kin.path_time(PROFILE, path)

    def _retire(self):
        now = self.clock.now()
        for m in sorted((m for m in self.moves if self._finish(m) <= now), key=lambda m: (self._finish(m), m)):
            self.expected.append(Completion(m, tuple(self.moves[m][0][-1]), self._finish(m)))
            self.rest[m] = tuple(self.moves.pop(m)[0][-1])

    @rule(m=st.sampled_from("ab"), vias=st.lists(points, min_size=0, max_size=3))
    def execute(self, m, vias):
        self._retire()
        path = [self.rest[m], *vias]
        if m in self.moves:
            with pytest.raises(ModuleMovingError):
                self.sim.execute(m, path, PROFILE)
        else:
            self.sim.execute(m, path, PROFILE)
            self.moves[m] = (path, self.clock.now())

    @rule(dt=st.floats(0.0, 2.0))
    def advance(self, dt):
        self.clock.advance(dt)

    @rule(m=st.sampled_from(["a", "b", None]))
    def stop(self, m):
        self._retire()
        now = self.clock.now()
        for k in sorted(self.moves) if m is None else [m]:
            if k in self.moves:
                path, start = self.moves.pop(k)
                self.rest[k] = kin.position_at(PROFILE, path, now - start)
                self.expected.append(Completion(k, self.rest[k], now, stopped=True))
        self.sim.stop(m)

    @rule()
    def poll(self):
        self._retire()
        assert self.sim.poll_completed() == self.expected
        self.expected = []

    @invariant()
    def positions_follow_kinematics(self):
        now = self.clock.now()
        for m, at in self.sim.positions().items():
            if m in self.moves and self._finish(m) > now:
                path, start = self.moves[m]
                assert at == kin.position_at(PROFILE, path, now - start)
                assert self.sim.moving(m)
            else:
                expected = self.moves[m][0][-1] if m in self.moves else self.rest[m]
                assert at == tuple(expected)
                assert not self.sim.moving(m)


TestSimulatorMachine = SimulatorMachine.TestCase
TestSimulatorMachine.settings = settings(max_examples=60, stateful_step_count=30, deadline=None)


# --------------------------------------------------------------------------
# clocks


def test_manual_clock():
    clock = ManualClock()
    assert clock.now() == 0.0
    assert clock.advance(1.5) == 1.5
    clock.set(1.5)
    clock.set(4.0)
    assert clock.now() == 4.0
    for bad in (lambda: clock.set(3.9), lambda: clock.advance(-0.1), lambda: clock.advance(math.nan),
                lambda: clock.set(math.inf)):
        with pytest.raises(ClockError):
            bad()
    assert clock.now() == 4.0
    assert issubclass(ClockError, TetherError) and issubclass(ClockError, ValueError)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(0.0, 1e6), max_size=20))
def test_manual_clock_never_runs_backwards(steps):
    clock, seen = ManualClock(), [0.0]
    for dt in steps:
        clock.advance(dt)
        seen.append(clock.now())
    assert seen == sorted(seen)


def test_monotonic_clock_is_monotone_and_starts_near_zero():
    clock = MonotonicClock()
    readings = [clock.now() for _ in range(1000)]
    assert 0.0 <= readings[0] < 60.0
    assert readings == sorted(readings)


def test_monotonic_clock_offsets_its_source():
    ticks = iter([100.0, 100.25, 101.0])
    clock = MonotonicClock(source=lambda: next(ticks))
    assert clock.now() == 0.25
    assert clock.now() == 1.0


def test_completions_come_in_the_order_the_motions_ended():
    """A restarted daemon hands over motions under way with their old start
    times: one that ended earlier may be retired later, and must still be
    reported first (the trace's times never go back)."""
    for look in ("poll", "snapshot"):
        clock, sim = make()
        clock.set(100.0)
        sim.execute("m2", [(900.0, 700.0), (900.0, 650.0)], PROFILE, start=99.0)   # ends at about 99.3
        sim.execute("m1", PATH, PROFILE, start=90.0)    # its execute retires m2 first; m1 ended at about 91
        done = sim.poll_completed() if look == "poll" else sim.snapshot()[1]
        assert [c.module_id for c in done] == ["m1", "m2"], look
        assert done[0].t < done[1].t < 100.0
