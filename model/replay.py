"""Replaying a trace through the model's own actions (docs/design.md §6): the validator's core.

Theory of operation. A trace (docs/design.md §8) is a claim: "starting from the
scenario's world, these steps happened at these times". The replay starts
from :func:`~tether.model.scheduler.initial_state` and drives the model's
own actions with the trace's parameters: Submit -> ``submit_request`` (which
queues a legal, non-immediate request at once; an illegal or immediate one
is owed a verdict before the time moves on), Reject -> ``reject_request``, the Commits of one request's cascade
-> one ``commit_move`` with the chain in post-order, Start -> ``start_move``
with geometry's IN_PROGRESS answer, Complete -> ``complete_move``. A step
the model does not enable is a violation, with the model's reason. Around
the actions sit the checks that only a recorded run needs: times never go
back; a Complete happens when the kinematics say the path ends and where
it ends; the owner it reports is the one the model computes; promises of
the attributes (notify, immediate, straight_line, non_disturbing) are kept;
every committed path is free in the STATIC perspective (so it is eventually
viable); and between events the shadows of the modules, placed by the
closed-form kinematics and sampled every ``SAMPLE`` seconds of trace time,
never overlap. A Quiesce must account for every open request. A scenario
that lists its requests is run with exactly those, in order (the trace of
another scenario is not its trace).

A trace may stop before its Quiesce (a daemon's journal read while it runs,
a run cut short): it is then a valid *prefix* if nothing so far breaks a
rule, reported with what it leaves open (requests not finished, a verdict,
a Start or a Notify owed at the last event's time, the scenario's requests
not yet submitted); ``complete=True`` (the CLI's ``--complete``) makes a
prefix an error. Times and places are compared by the one tolerance rule
(:mod:`tether.model.tolerance`).

Some obligations are only known to be broken later (an illegal request that
is never rejected, a Notify that never comes): they are kept open until the
time moves on, and then reported at the event that created them, so the
report always names the first event that breaks the rules.

:func:`validate` is the pure core (events in, a :class:`Verdict` out):
``tether validate`` (tether.runtime.validate) reads the text around it,
and the daemon's crash recovery will replay its journal with it. Events
are read by the one reader, :func:`tether.model.events.from_json`, and
every step is the model's own action with its own guard: the replay adds
only what a recorded run needs (times, kinematics, promises, sampling).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from tether.model.attributes import Attribute
from tether.model.search import Blocked, find_commitment
from tether.model.engine import Engine, EngineError, Output
from tether.model.events import (NAMES, Cancel, Commit, Complete, EventError, Halt, Leave, Notify, Quiesce,
                                 Reject, Start, Submit, from_json)
from tether.model.kinematics import path_time, position_at
from tether.model.policy import committable, startable
from tether.model.scheduler import (FINISHED, WORLD, Commitment, Move, Perspective, RequestRecord, State, Status,
                                    displacement_refusal, placements)
from tether.model.tolerance import later, same_point, same_time
from tether.model.world import Point, Request, Scenario

SAMPLE = 0.005       # s of trace time between collision samples

END = "end of the trace"   # where a trace that must be whole, and is not, breaks


@dataclass(frozen=True, slots=True)
class Violation:
    """The first event that breaks the rules: 1-based index, source line, what and why."""

    index: int
    line: int
    action: str
    ident: str
    reason: str

    def __str__(self) -> str:
        if self.action == END:
            return f"invalid at the end of the trace (after event {self.index - 1}): {self.reason}"
        what = f"{self.action} {self.ident}" if self.ident else self.action
        return f"invalid at event {self.index} (line {self.line}): {what}: {self.reason}"


@dataclass(frozen=True, slots=True)
class Verdict:
    """The replay's answer: the first violation, if any; else whether the
    trace is whole (it ends with its Quiesce) or a valid *prefix*, and what
    a prefix leaves open."""

    events: int
    violation: Violation | None = None
    complete: bool = True
    open: tuple[str, ...] = ()
    halted: str | None = None     # the safety monitor's reason, when the run ends with a Halt

    @property
    def valid(self) -> bool:
        return self.violation is None

    def __str__(self) -> str:
        if self.violation is not None:
            return str(self.violation)
        if self.halted is not None:
            return f"valid: {self.events} events, ending with the cell halted: {self.halted}"
        if self.complete:
            return f"valid: {self.events} events"
        return f"valid prefix: {self.events} events (no Quiesce yet); still open: {_listing(self.open)}"


def _listing(items: Sequence[str]) -> str:
    if not items:
        return "nothing"
    shown = ", ".join(items[:12])
    return shown + (f" and {len(items) - 12} more" if len(items) > 12 else "")


class _Broken(Exception):
    """Internal control flow only: a rule is broken; :func:`validate` turns it into a value."""

    def __init__(self, violation: Violation) -> None:
        super().__init__(str(violation))
        self.violation = violation


def _show(p: Point) -> str:
    return f"[{p[0]:g}, {p[1]:g}]"


def _describe(r: Request, rid: str | None) -> str:
    name = f"{rid} " if rid else ""
    return f"{name}({r.process}: {r.module} to {_show(r.to)}, attributes {list(r.attributes)})"


# --- the replay --------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class _Here:
    """Where an event is in the trace, for reports."""

    index: int
    line: int
    action: str
    ident: str

    def broken(self, reason: str) -> _Broken:
        return _Broken(Violation(self.index, self.line, self.action, self.ident, reason))


@dataclass(frozen=True, slots=True)
class _Link:
    """One Commit of a cascade not yet closed by the request's own move."""

    here: _Here
    move: str
    module: str
    path: tuple[Point, ...]


class _Replay:
    """The model state plus what the trace still owes (open obligations)."""

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.engine = Engine(scenario)   # the decisions come from the trace; the rules from the engine
        self.geo = self.engine.geometry
        self.finished: dict[str, RequestRecord] = {}   # model rid -> last record of a request that left the state
        self.requests: dict[str, str] = {}          # trace request id -> model request id
        self.moves: dict[str, str] = {}             # trace move id -> model move id
        self.trace_ids: dict[str, str] = {}         # model request id -> trace request id
        self.started_at: dict[str, float] = {}      # model move id -> start time (kept after completion)
        self.precedence: dict[str, int] = {}        # model move id -> the trace's precedence
        self.cascade: list[_Link] = []
        self.cascade_request: str | None = None
        self.cascade_precedence = 0
        self.cascade_t = 0.0
        self.undecided: dict[str, tuple[_Here, str]] = {}   # model rid -> must be rejected / decided now
        self.must_start: dict[str, _Here] = {}              # model vid of an immediate move -> its Commit
        self.must_notify: dict[str, _Here] = {}             # model rid -> its Complete
        self.must_cancel: dict[str, _Here] = {}             # model rid -> the Leave that withdrew it
        self.now = 0.0
        self.quiesced = False
        self.halted: Halt | None = None              # the run ended with the safety monitor's Halt
        self.submitted = 0                          # how many Submits so far (the scenario's requests, in order)
        for vid, mv in self.state.moves.items():   # motions under way at time 0
            self.moves[vid] = vid
            self.started_at[vid] = 0.0
        self.last: _Here | None = None

    @property
    def state(self) -> State:
        return self.engine.state

    def _do(self, here: _Here, action, *args) -> Output:
        """One of the engine's actions, given the trace's parameters; a step
        the model does not enable is a violation, with the model's reason."""
        try:
            out = action(*args)
        except EngineError as refused:
            raise here.broken(str(refused)) from None
        self.finished.update((e.id, e) for e in out.retired)
        return out

    # -- one event -------------------------------------------------------------

    def event(self, index: int, line: int, obj: object) -> None:
        raw = obj if isinstance(obj, dict) else {}
        action = raw.get("action")
        ident = (raw.get("move") if action in ("Commit", "Start", "Complete")
                 else raw.get("process") if action == "Leave" else raw.get("request"))
        here = _Here(index, line, action if isinstance(action, str) else "?",
                     ident if isinstance(ident, str) else "")
        self.last = here
        try:
            ev = from_json(obj)   # the one reader of trace events (events.EVENTS)
        except EventError as bad:
            raise here.broken(f"malformed event: {bad}") from None
        if self.quiesced:
            raise here.broken(f"event after the {'Halt' if self.halted else 'Quiesce'}, which must be last")
        t = ev.t
        if t < self.now:
            raise here.broken(f"time goes backwards (t={t!r} after t={self.now!r})")
        if self.cascade and not (isinstance(ev, Commit) and ev.request == self.cascade_request):
            self._unfinished_cascade()
        if t > self.now or isinstance(ev, Quiesce):
            self._settle_obligations()
        if t > self.now:
            self._advance(here, t)
        getattr(self, "_" + NAMES[type(ev)].lower())(here, ev, t)

    def finish(self) -> tuple[str, ...]:
        """The end of the trace: let running motions end (sampling them);
        what is still open when it stops before its Quiesce. What is owed
        at the last event's time (a verdict, a Start, a Notify, the rest of
        a cascade) could still follow it, so it is open, not broken."""
        if self.last is not None and self.halted is None:
            ends = [self._finish_time(mv) for mv in self._running()]
            if ends:
                self._sample(self.last, self.now, max(ends))
        if self.quiesced:
            return ()
        out = [f"{self.trace_ids[e.id]} ({'awaiting its verdict' if e.status is Status.PENDING else e.status.value})"
               for e in sorted(self.state.requests.values(), key=lambda e: e.seq)
               if e.status not in FINISHED]
        if self.cascade:
            out.append(f"the cascade of {self.cascade_request} (its own move not committed yet)")
        out += [f"the Start of {self._trace_move(vid)}" for vid in self.must_start]
        out += [f"the Notify of {self.trace_ids[rid]}" for rid in self.must_notify]
        out += [f"the Cancel of {self.trace_ids[rid]} (its process left)" for rid in self.must_cancel]
        unsent = len(self.scenario.requests) - self.submitted
        if unsent > 0:
            out.append(f"{unsent} of the scenario's requests not submitted")
        return tuple(out)

    # -- time ------------------------------------------------------------------

    def _running(self) -> list[Move]:
        return [mv for mv in self.state.moves.values() if mv.started is not None]

    def _finish_time(self, mv: Move) -> float:
        return mv.started + path_time(self.state.profile, mv.path)

    def _advance(self, here: _Here, t: float) -> None:
        for mv in self._running():
            end = self._finish_time(mv)
            if later(t, end):
                raise here.broken(f"move {self._trace_move(mv.id)} ({mv.module}) ended at t={end!r} "
                                  f"but no Complete was recorded before t={t!r}")
        self._sample(here, self.now, t)
        self.now = t

    def _sample(self, here: _Here, t0: float, t1: float) -> None:
        """Shadows of every moving module against every other, densely in (t0, t1]."""
        running = self._running()
        if not running:
            return
        end = min(t1, max(self._finish_time(mv) for mv in running))
        if end <= t0:
            return
        ws, profile = self.scenario.workspace, self.state.profile
        moving = {mv.module for mv in running}
        still = [(mid, self.scenario.module(mid).shadow(ws, u.at))
                 for mid, u in self.state.modules.items() if mid not in moving]
        n = max(1, math.ceil((end - t0) / SAMPLE))
        for k in range(1, n + 1):
            t = end if k == n else t0 + k * SAMPLE
            shadows = [(mv.module, self.scenario.module(mv.module).shadow(
                ws, position_at(profile, mv.path, t - mv.started))) for mv in running]
            for i, (a, ra) in enumerate(shadows):
                for b, rb in shadows[i + 1:] + still:
                    if ra.overlaps(rb):
                        raise here.broken(f"collision between {a} and {b} at t={t:.6f}")

    def _settle_obligations(self) -> None:
        owed = [(h, f"illegal request was not rejected at once ({why})" if why else
                 "immediate request was neither committed nor rejected at once")
                for h, why in self.undecided.values()]
        owed += [(h, "an immediate request's move must start at the commit time") for h in self.must_start.values()]
        owed += [(h, "no Notify at the completion time of a notify request") for h in self.must_notify.values()]
        owed += [(h, f"its process left, but request {self.trace_ids[rid]} was not cancelled")
                 for rid, h in self.must_cancel.items()]
        if owed:
            here, reason = min(owed, key=lambda o: o[0].index)
            raise here.broken(reason)

    def _unfinished_cascade(self) -> None:
        first = self.cascade[0].here
        e = self.state.requests[self.requests[self.cascade_request]]
        raise first.broken(f"the commits for request {self.cascade_request} end without the move of "
                           f"its own module {e.module}")

    # -- ids -------------------------------------------------------------------

    def _entry(self, here: _Here, trace_rid: str) -> RequestRecord:
        rid = self.requests.get(trace_rid)
        if rid is None:
            raise here.broken(f"unknown request {trace_rid}")
        return self._record(rid)

    def _record(self, rid: str) -> RequestRecord:
        """A request's record: open in the engine's state, or its last one."""
        found = self.state.requests.get(rid)
        return found if found is not None else self.finished[rid]

    def _trace_move(self, vid: str) -> str:
        return next((k for k, v in self.moves.items() if v == vid), vid)

    def _move(self, here: _Here, ev: Start | Complete) -> str:
        trace_vid = ev.move
        vid = self.moves.get(trace_vid)
        if vid is None and here.action == "Complete":
            vid = self._world_move(ev)
            if vid is not None:
                self.moves[trace_vid] = vid
        if vid is None:
            raise here.broken(f"unknown move {trace_vid}: it was never committed")
        return vid

    def _world_move(self, ev: Complete) -> str | None:
        """Another implementation's id for a motion under way at time 0."""
        u = self.state.modules.get(ev.module)
        mv = self.state.moves.get(u.move) if u is not None and u.move is not None else None
        if mv is not None and mv.request == WORLD and mv.id not in self.moves.values():
            return mv.id
        return None

    # -- the actions ---------------------------------------------------------------

    def _submit(self, here: _Here, ev: Submit, t: float) -> None:
        trace_rid = ev.request
        request = Request(ev.process, ev.module, ev.to, ev.attributes)
        if trace_rid in self.requests:
            raise here.broken(f"duplicate request id {trace_rid}")
        self._as_listed(here, trace_rid, request)
        out = self._do(here, self.engine.submit, request, t)
        rid = out.events[0].request
        self.requests[trace_rid], self.trace_ids[rid] = rid, trace_rid
        e = self._record(rid)
        if e.status is Status.PENDING:      # illegal, or immediate: a verdict is owed now
            self.undecided[rid] = (here, e.reason or "")

    def _as_listed(self, here: _Here, trace_rid: str, request: Request) -> None:
        """A scenario that lists its requests is run with exactly those, in
        order: the trace of another scenario, or of another run, is not its
        trace."""
        listed = self.scenario.requests
        k, self.submitted = self.submitted, self.submitted + 1
        if not listed:
            return
        if k >= len(listed):
            raise here.broken(f"request {trace_rid} is not in the scenario (it lists {len(listed)})")
        want = listed[k]
        same = (want.process == request.process and want.module == request.module
                and same_point(want.to, request.to) and tuple(want.attributes) == tuple(request.attributes)
                and (want.id is None or want.id == trace_rid))
        if not same:
            raise here.broken(f"the scenario's request {k + 1} is {_describe(want, want.id)}, "
                              f"the trace submits {_describe(request, trace_rid)}")

    def _reject(self, here: _Here, ev: Reject, t: float) -> None:
        e = self._entry(here, ev.request)
        reason = ev.reason
        if e.id in self.must_cancel:
            raise here.broken("rejected a legal request (withdrawn by its process's Leave: it is cancelled)")
        if e.status is Status.QUEUED and not e.has(Attribute.IMMEDIATE):
            raise here.broken("rejected a legal request")
        if e.id in self.undecided and not self.undecided[e.id][1]:
            c = find_commitment(self.state, self.geo, e.id, t)
            if not isinstance(c, Blocked):
                raise here.broken("rejected an immediate request that could start now")
        self._do(here, self.engine.reject, e.id, reason, t)
        self.undecided.pop(e.id, None)

    def _commit(self, here: _Here, ev: Commit, t: float) -> None:
        trace_vid, trace_rid = ev.move, ev.request
        module, path, precedence = ev.module, ev.path, ev.precedence
        if trace_vid in self.moves or any(link.move == trace_vid for link in self.cascade):
            raise here.broken(f"duplicate move id {trace_vid}")
        e = self._entry(here, trace_rid)
        if e.id in self.undecided and self.undecided[e.id][1]:
            raise here.broken(f"committed an illegal request ({self.undecided[e.id][1]})")
        u = self.state.modules.get(module)
        if u is None:
            raise here.broken(f"unknown module {module}")
        if not self.cascade:
            planned = [self.precedence[vid] for vid in self.state.moves if vid in self.precedence]
            if planned and precedence >= min(planned):
                raise here.broken(f"precedence {precedence} is not below that of every planned move "
                                  f"({min(planned)})")
            self.cascade_request, self.cascade_precedence, self.cascade_t = trace_rid, precedence, t
        elif precedence != self.cascade_precedence:
            raise here.broken(f"precedence {precedence} differs from its cascade's ({self.cascade_precedence})")
        elif not same_time(t, self.cascade_t):
            raise here.broken("the commits of one cascade must share one time")
        link = _Link(here, trace_vid, module, path)
        if module != e.module:
            self._displacement(here, e, link)
            self.cascade.append(link)
            return
        chain, self.cascade = self.cascade + [link], []
        self._commit_chain(here, e, chain, precedence, t)

    def _displacement(self, here: _Here, e: RequestRecord, link: _Link) -> None:
        # The model's rule, checked at the displacement's own event.
        why = displacement_refusal(self.state, e, link.module, [prev.module for prev in self.cascade])
        if why:
            raise here.broken(why)

    def _commit_chain(self, here: _Here, e: RequestRecord, chain: list[_Link], precedence: int, t: float) -> None:
        immediate = e.has(Attribute.IMMEDIATE)
        commitment = Commitment(tuple((link.module, link.path) for link in chain), start_now=immediate,
                                step=3 if len(chain) > 1 else 2)
        out = self._do(here, self.engine.commit, e.id, commitment, t)   # the model's guard, all of it
        vids = [c.move for c in out.events if isinstance(c, Commit)]
        for link, vid in zip(chain, vids):
            self.moves[link.move] = vid
            self.precedence[vid] = precedence
        self.undecided.pop(e.id, None)
        if immediate:
            self.must_start[vids[-1]] = here
            self.started_at[vids[-1]] = t

    def _start(self, here: _Here, ev: Start, t: float) -> None:
        vid = self._move(here, ev)
        mv = self.state.moves.get(vid)
        if mv is not None and ev.module is not None and ev.module != mv.module:
            raise here.broken(f"move {here.ident} is for module {mv.module}, not {ev.module!r}")
        if vid in self.must_start:          # an immediate move, started by its commit
            del self.must_start[vid]
            return
        if mv is None:
            raise here.broken(f"double start: move {here.ident} has already run "
                              f"(started at t={self.started_at[vid]!r})")
        if mv.started is not None:
            raise here.broken(f"double start: move {here.ident} already started at t={mv.started!r}")
        if not startable(self.state, self.geo, vid, t):
            pl = placements(self.state, Perspective.IN_PROGRESS, t, considered=mv, exclude=mv.module)
            hits = ", ".join(self.geo.hits(mv.module, mv.path, pl)) or "the workspace edge"
            raise here.broken(f"a move started before the IN_PROGRESS perspective allowed it (it hits {hits})")
        self._do(here, self.engine.start, vid, t)
        self.started_at[vid] = t

    def _complete(self, here: _Here, ev: Complete, t: float) -> None:
        vid = self._move(here, ev)
        module, at, owner = ev.module, ev.at, ev.owner
        mv = self.state.moves.get(vid)
        if mv is None:
            raise here.broken(f"move {here.ident} is not in progress (it has already completed)")
        if mv.started is None:
            raise here.broken(f"move {here.ident} is not in progress (it was never started)")
        if module != mv.module:
            raise here.broken(f"move {here.ident} is for module {mv.module}, not {module}")
        end = self._finish_time(mv)
        if not same_time(t, end):
            raise here.broken(f"a time the kinematics cannot produce: the path ends at t={end!r}, not t={t!r}")
        if not same_point(at, mv.path[-1]):
            raise here.broken(f"completed at {_show(at)}, but the path ends at {_show(mv.path[-1])}")
        out = self._do(here, self.engine.completed, mv.module, mv.path[-1], t)
        expected = self.state.modules[mv.module].owner
        if owner != expected:
            raise here.broken(f"wrong owner after the move: {owner!r}, the rules give {expected!r}")
        for n in out.events:
            if isinstance(n, Notify):
                self.must_notify[n.request] = here

    def _notify(self, here: _Here, ev: Notify, t: float) -> None:
        e = self._entry(here, ev.request)
        process = ev.process
        if e.id not in self.must_notify:
            if e.has(Attribute.NOTIFY):
                raise here.broken("Notify not at the completion time of the request's own move")
            raise here.broken("Notify for a request without the notify attribute")
        if process != e.process:
            raise here.broken(f"Notify to process {process}, but the request is {e.process}'s")
        del self.must_notify[e.id]

    def _leave(self, here: _Here, ev: Leave, t: float) -> None:
        out = self._do(here, self.engine.leave, ev.process, t)
        for c in out.events:   # the Cancels the model says follow, at this time
            if isinstance(c, Cancel):
                self.must_cancel[c.request] = here
                self.undecided.pop(c.request, None)

    def _cancel(self, here: _Here, ev: Cancel, t: float) -> None:
        rid, process = ev.request, ev.process
        e = self._entry(here, rid)
        if e.id in self.must_cancel:      # withdrawn by its process's Leave
            if process != e.process:
                raise here.broken(f"Cancel for process {process}, but the request is {e.process}'s")
            del self.must_cancel[e.id]
            return
        self._do(here, self.engine.cancel, e.id, process, t)
        self.undecided.pop(e.id, None)

    def _quiesce(self, here: _Here, ev: Quiesce, t: float) -> None:
        listed = [rid for rid, _ in ev.waiting]
        for mv in self._running():
            raise here.broken(f"Quiesce while move {self._trace_move(mv.id)} ({mv.module}) is in progress")
        if self.submitted < len(self.scenario.requests):
            raise here.broken(f"Quiesce before the scenario's request {self.submitted + 1} was submitted")
        for rid in listed:
            e = self._entry(here, rid)
            if e.status in FINISHED:
                raise here.broken(f"request {rid} is listed as waiting but is {e.status.value}")
            c = committable(self.state, self.geo, e.id, t)   # §3.3.1 on the state as it is now
            if c is not None:
                raise here.broken(f"request {rid} is listed as waiting, but it can be committed now "
                                  f"(step {c.step} of §3.3.1 finds {'a cascade' if c.step == 3 else 'a path'})")
        for e in sorted(self.state.requests.values(), key=lambda e: e.seq):
            if e.status not in FINISHED and self.trace_ids[e.id] not in listed:
                raise here.broken(f"request lost: {self.trace_ids[e.id]} is {e.status.value}, "
                                  "neither done nor rejected nor listed as waiting")
        self.quiesced = True

    def _halt(self, here: _Here, ev: Halt, t: float) -> None:
        """The safety monitor stopped the cell: the run ends here. Whatever
        was owed at this instant (a Start, a Notify) is void: nothing moves
        after a Halt. It must say where every module came to rest."""
        at = dict(ev.at)
        missing = [m for m in self.state.modules if m not in at]
        if missing or len(at) != len(self.state.modules):
            unknown = [m for m in at if m not in self.state.modules]
            raise here.broken(f"a Halt must give every module's place: missing {', '.join(missing) or '-'}, "
                              f"unknown {', '.join(unknown) or '-'}")
        self.halted = ev
        self.quiesced = True


# --- the core ----------------------------------------------------------------------

def resume(scenario: Scenario, events: Sequence[tuple[int, object]]) -> tuple[Verdict, Engine]:
    """Replay a recorded run (a daemon's journal) and hand back the engine
    in the state it left, with the verdict on the run so far: a daemon
    restarting resumes from exactly what the rules of ``tether validate``
    accept."""
    replay = _Replay(scenario)
    try:
        for index, (line, ev) in enumerate(events, start=1):
            replay.event(index, line, ev)
    except _Broken as broken:
        return Verdict(len(events), broken.violation), replay.engine
    return Verdict(len(events), complete=replay.quiesced, halted=_why(replay)), replay.engine


def _why(replay: _Replay) -> str | None:
    return None if replay.halted is None else f"t={replay.halted.t:.3f}: {replay.halted.reason}"


def validate(scenario: Scenario, events: Sequence[tuple[int, object]], complete: bool = False) -> Verdict:
    """Replay ``events`` ((line, event) pairs) from the scenario's world; the
    first violation, if any. A trace without its Quiesce is a valid prefix
    (with what it leaves open), or, when ``complete`` is asked for, broken
    at its end."""
    replay = _Replay(scenario)
    try:
        for index, (line, ev) in enumerate(events, start=1):
            replay.event(index, line, ev)
        still = replay.finish()
    except _Broken as broken:
        return Verdict(len(events), broken.violation)
    if replay.quiesced:
        return Verdict(len(events), halted=_why(replay))
    if complete:
        line = (events[-1][0] + 1) if events else 1
        return Verdict(len(events), Violation(len(events) + 1, line, END, "",
                                              f"the trace stops before its Quiesce; still open: {_listing(still)}"))
    return Verdict(len(events), complete=False, open=still)


