"""The engine: the one place that drives the scheduler's actions in sequence.

Theory of operation. In the manner of h11's ``Connection``, the engine is
sans-I/O: the caller feeds it what happened (a process's request, a
request withdrawn, a process leaving, a motion that completed, the time
passing) and gets back
what the engine decided: trace events, and controller commands to carry
out. It never reads a clock, never sleeps and never talks to hardware, so
one engine serves every driver: ``tether schedule`` (with a simulated
clock), the Hypothesis state machine, the demo, the benchmarks, and the
daemon (with the real clock and controller).

It owns the scheduler state (:class:`~tether.model.scheduler.State`), the
geometry, the memo the policy keeps across control cycles, and the policy
settings (one frozen :class:`Settings`). The state stays bounded over a
run of any length: after every step the requests that have finished
(done, rejected, cancelled) leave it, handed to the caller in ``Output.retired`` (for
the trace, the journal, a client's status query); what is open is indexed
by the modules' queues.

A control cycle (:meth:`Engine.cycle`) is the policy's
:func:`~tether.model.policy.advance` at time ``now``; :meth:`Engine.wake`
says when the engine next needs one: at the earliest end of a motion, or
one tick on while a committed move waits for modules in motion to clear
its way (its IN_PROGRESS world shrinks as they move, §3.3.2).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace

from tether.model.errors import TetherError
from tether.model.events import Cancel, Event, Quiesce, Reject
from tether.model.geometry import ContourGeometry, Geometry
from tether.model.policy import CONTENTION_WEIGHT, PATIENCE, WINDOW, advance, behind, retired, startable
from tether.model.search import Found, Search, answer_now, answered, asking, searches, wanted
from tether.model.scheduler import (Commitment, Execute, RequestRecord, State, Step, cancel_request, commit_move,
                                    complete_move, initial_state, leave_process, reject_request, retire, start_move,
                                    submit_request)
from tether.model.tolerance import same_point
from tether.model.world import Point, Request, Scenario


class EngineError(TetherError):
    """A driver told the engine something that cannot be (a completion of a
    module that is not moving, at a place its path does not end)."""


@dataclass(frozen=True, slots=True)
class Settings:
    """The policy's settings (see :mod:`tether.model.policy`) and the tick."""

    window: int = WINDOW              # per module and cycle, requests that can start now compared
    patience: int = PATIENCE          # passes before the oldest request is served next
    weight: float = CONTENTION_WEIGHT  # s of move time one clashing rival request is worth
    tick: float = 0.05                # s between cycles while a committed move waits for moving modules
    memo: bool = True                 # answers kept across cycles (False: all searched afresh, same decisions)
    defer: bool = False               # displacement searches left to the caller (Engine.searches; needs memo)
    budget: int | None = None         # questions asked afresh per cycle at most (None: no limit; needs memo)
    choose: Callable | None = None    # experiments only: the choice across modules (policy.advance)


# The daemon's settings: a control cycle's compute is bounded (the
# displacement searches run off the control loop, at most two questions
# asked afresh and one commit per cycle), whatever the backlog. Offline
# drivers (tether schedule, the demo, the benchmarks of the policy) keep the
# defaults, which decide everything that can be decided at once.
REALTIME = Settings(defer=True, budget=2)


@dataclass(frozen=True, slots=True)
class Output:
    """What one input made the engine decide."""

    events: tuple[Event, ...] = ()
    commands: tuple[Execute, ...] = ()
    retired: tuple[RequestRecord, ...] = ()   # requests that finished and left the state

    def __add__(self, other: Output) -> Output:
        return Output(self.events + other.events, self.commands + other.commands, self.retired + other.retired)


def control_cycle(state: State, geo: Geometry, now: float, settings: Settings, memo: dict,
                  observe: Callable[[str, Step], None] | None = None) -> Step:
    """The policy's cycle (policy.advance) as these settings run it, with the
    caller's memo (unused when ``settings.memo`` is off); ``observe``: see
    advance."""
    s = settings
    return advance(state, geo, now, memo=memo if s.memo else None, choose=s.choose, window=s.window,
                   patience=s.patience, weight=s.weight, defer=s.defer, budget=s.budget, observe=observe)


class Engine:
    """Events in, state and commands out; no I/O (module docstring)."""

    def __init__(self, scenario: Scenario, settings: Settings = Settings(),
                 geometry: Geometry | None = None) -> None:
        self.settings = settings
        self.geometry = geometry or ContourGeometry.of(scenario)
        self.state: State = initial_state(scenario)
        self.memo: dict = {}

    # --- what happened ----------------------------------------------------------

    def submit(self, request: Request, now: float) -> Output:
        """A process's request arrives. A client's id already taken by an open
        request is replaced by the engine's own (``r<n>``); the Submit event
        says which id the request got."""
        step = submit_request(self.state, request, now, self.geometry.inside)
        if not step.enabled and request.id is not None and request.process not in self.state.left:
            step = submit_request(self.state, replace(request, id=None), now, self.geometry.inside)
        if not step.enabled:
            raise EngineError(step.why)
        return self._take(step)

    def leave(self, process: str, now: float) -> Output:
        """A process leaves (its session ended, or it died)."""
        step = leave_process(self.state, process, now)
        if not step.enabled:
            raise EngineError(step.why)
        return self._take(step)

    def cancel(self, rid: str, process: str, now: float) -> Output:
        """A process withdraws one of its requests not yet committed; refused
        (EngineError, with the reason) for a committed one or another's."""
        step = cancel_request(self.state, rid, process, now)
        if not step.enabled:
            raise EngineError(step.why)
        return self._take(step)

    def completed(self, module: str, at: Point, now: float) -> Output:
        """The controller reports that the module's motion ended at ``at``."""
        u = self.state.modules.get(module)
        if u is None or u.move is None or self.state.moves[u.move].started is None:
            raise EngineError(f"module {module} is not moving")
        mv = self.state.moves[u.move]
        end = mv.path[-1]
        if not same_point(at, end):
            raise EngineError(f"module {module} came to rest at [{at[0]:g}, {at[1]:g}], "
                              f"not at the end of its path [{end[0]:g}, {end[1]:g}]")
        return self._take(complete_move(self.state, u.move, now), (mv.request,))

    def cycle(self, now: float) -> Output:
        """One control cycle at time ``now``: verdicts, starts, commits (§3.3)."""
        return self._take(control_cycle(self.state, self.geometry, now, self.settings, self.memo))

    # --- searches left to the caller (Settings.defer) ------------------------------------
    # A displacement search can take many milliseconds; with ``defer`` the
    # cycle leaves it to the caller, who runs search.search(job, geometry)
    # wherever it likes (the daemon: on a worker thread, with a geometry of
    # its own) and hands the answer back. A returned answer is used only
    # once it is confirmed for the world of the moment, as every kept answer is.

    def searches(self) -> list[Search]:
        """The displacement searches asked for since the last call, oldest first."""
        return searches(self.memo)

    def asking(self) -> bool:
        """Whether searches have been asked for since the last :meth:`searches`."""
        return asking(self.memo)

    def wanted(self, job: Search) -> bool:
        """Whether the job's answer is still wanted (its request open, not asked again since)."""
        return wanted(self.memo, job)

    def answer(self, found: Found) -> bool:
        """A search's answer; the next cycle uses it. False: no longer wanted."""
        return answered(self.memo, self.state, found)

    def answer_searches(self, geometry: Geometry | None = None) -> int:
        """Run every search asked for and still wanted, here and now, and hand
        the answers back (search.answer_now); how many were kept."""
        return answer_now(self.memo, self.state, geometry or self.geometry)

    # --- decisions made elsewhere ------------------------------------------------------
    # A recorded run (another implementation's trace, the daemon's journal
    # after a restart) is replayed through the same actions and guards: the
    # engine then takes the decision it is given instead of choosing one.

    def reject(self, rid: str, reason: str, now: float) -> Output:
        """The daemon rejected a request awaiting its verdict."""
        return self._take(reject_request(self.state, rid, reason, now))

    def commit(self, rid: str, commitment: Commitment, now: float) -> Output:
        """The daemon committed this chain of moves for the request (the
        guard checks all that a commitment must be)."""
        return self._take(commit_move(self.state, rid, commitment, now, self.geometry))

    def start(self, vid: str, now: float) -> Output:
        """The daemon started a committed move (free in its IN_PROGRESS perspective, or refused)."""
        return self._take(start_move(self.state, vid, startable(self.state, self.geometry, vid, now), now))

    # --- what it needs ----------------------------------------------------------------

    def wake(self, now: float) -> float | None:
        """When the next control cycle is needed (None: not until something
        happens): the earliest end of a motion, and one tick on while a
        committed move waits to start, or while the budget left requests unexamined."""
        moving = [mv.predicted_finish for mv in self.state.moves.values() if mv.started is not None]
        waiting = any(mv.started is None for mv in self.state.moves.values())
        times = moving + ([now + self.settings.tick] if (waiting and moving) or behind(self.memo) else [])
        return max(min(times), now) if times else None

    def moving(self) -> bool:
        return any(mv.started is not None for mv in self.state.moves.values())

    def waiting(self) -> tuple[tuple[str, str], ...]:
        """The queued requests, oldest first, with what each waits for."""
        return tuple((e.id, self.state.waiting_reason(e)[0]) for e in self.state.queued())

    def quiesce(self, now: float) -> Quiesce:
        """The last event of a run: the requests still waiting, and why."""
        return Quiesce(now, self.waiting())

    @property
    def requests(self) -> Mapping[str, RequestRecord]:
        """The open requests (and finished ones a planned move still names)."""
        return self.state.requests

    # --- bookkeeping --------------------------------------------------------------------

    def _take(self, step: Step, finishing: tuple[str, ...] = ()) -> Output:
        """Adopt a step's state; the requests it may have finished (its
        Rejects and Cancels, and the request of a completed move) retire."""
        if not step.enabled:
            raise EngineError(step.why)
        ended = [e.request for e in step.events if isinstance(e, (Reject, Cancel))]
        self.state, gone = retire(step.state, [*finishing, *ended])
        if gone:
            retired(self.memo, [e.id for e in gone])
        return Output(step.events, step.commands, gone)
