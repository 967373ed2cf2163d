"""The scheduling policy: which enabled action to take next (§3.3).

The actions in :mod:`tether.model.scheduler` say what *may* happen; this
module decides what *does*, as the daemon's control cycle: judge the
requests that await a verdict (reject the illegal, start immediate ones or
reject them when they cannot start now), start every committed move that is
free in its IN_PROGRESS perspective (highest precedence first), then commit
one serviceable queued request. Requests are served on availability (§3.2),
for throughput. For each module, of its first WINDOW requests that can start
at once (or, when none can, of those that can be committed), the one with
the least *cost* goes first: the time of its move, less CONTENTION_WEIGHT
for every other module's queued request whose destination clashes with its
own. A module so works through what is near before travelling far, and
visits contested places early, while their rivals still have other work; left
to the end, contested places are visited one module after another, with
nothing to overlap the waits. The oldest request that could be committed
may be passed over so at most PATIENCE times (ageing: a request passed over
that often is served next, so every satisfiable request gets its turn;
scheduler.aged_first, the spec's AgedFirst). Across modules, a move
that can start at once goes before one that must wait, since committing a
waiting move first would put its path in the way of moves that could run
now. Repeat until nothing is enabled.

:func:`enabled_actions` lists every enabled action with its parameters, so
the conformance tests can compare the model's choices with the spec's.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace

from tether.model.search import Blocked, asked_afresh, find_commitment, forget
from tether.model.errors import InternalError
from tether.model.events import Event
from tether.model.kinematics import path_time
from tether.model.geometry import Geometry
from tether.model.scheduler import (Commitment, RequestRecord, Execute, Perspective, State, Status, Step, commit_move,
                                    aged_first, note_waiting, passed_over, placement, placements, reject_request,
                                    start_move)

PATIENCE = 10             # how often a module's oldest committable request may be passed over
WINDOW = 32               # per module and cycle, how many requests that can start now are compared
CONTENTION_WEIGHT = 0.1   # s of move time that one clashing request of another module is worth


@dataclass(frozen=True, slots=True)
class Action:
    """One enabled action with its parameters (spec action name first)."""

    name: str                       # RejectRequest, CommitMove, StartMove
    request: str | None = None
    move: str | None = None
    commitment: Commitment | None = None
    reason: str | None = None
    passes: str | None = None       # CommitMove: the older request it passes over (its age grows)


def contention(geo: Geometry, entry: RequestRecord, queued: list[RequestRecord]) -> int:
    """How many of the other modules' ``queued`` requests head for a place
    that clashes with ``entry``'s destination."""
    return sum(1 for q in queued if _rivals(geo, entry, q))


def _rivals(geo: Geometry, e: RequestRecord, q: RequestRecord) -> bool:
    """Requests of two modules whose destinations clash."""
    return q.module != e.module and geo.clash(e.module, e.to, q.module, q.to)


class Clashes:
    """contention() for the requests of the queues, kept across cycles.

    Which requests' destinations clash depends on nothing but the
    destinations, so each queued request is compared with the other
    modules' once, when it is first seen, not at every cycle (a pure
    function's cache, like the geometry's memo). What is new and what has
    gone is found by differences of key sets, so a cycle does not walk every
    request; a request no longer queued (committed, or gone) stops counting.
    ``count`` equals :func:`contention` over the queued requests."""

    def __init__(self) -> None:
        self.pairs: dict[str, set[str]] = {}                 # rid -> its rivals' ids
        self.by_module: dict[str, dict[str, RequestRecord]] = {}     # the indexed requests, per module
        self.seen: set[str] = set()                          # every id looked at, queued or not

    def update(self, geo: Geometry, requests: Mapping[str, RequestRecord]) -> Mapping[str, RequestRecord]:
        """Index the queued requests not seen yet; forget those gone from
        ``requests``. Returns ``requests``, for :meth:`count`.

        New requests are the newest keys (a dict keeps insertion order and
        the scheduler adds requests at its end), so they are read off its
        tail; only when the counts do not add up (a request left without
        :meth:`forget`) are the key sets compared whole."""
        fresh = []
        for rid in reversed(requests):
            if rid in self.seen:
                break
            fresh.append(rid)
        if len(self.seen) + len(fresh) != len(requests):
            self.forget(self.seen - requests.keys())
            fresh = list(requests.keys() - self.seen)
        for rid in reversed(fresh):
            self.seen.add(rid)
            e = requests[rid]
            if e.status is not Status.QUEUED:
                continue
            mine = self.pairs[rid] = set()
            others = [q for mid, group in self.by_module.items() if mid != e.module for q in group.values()]
            if hasattr(geo, "clashing"):   # many at once, where the geometry can
                rivals = [others[k] for k in geo.clashing(e.module, e.to, [(q.module, q.to) for q in others])]
            else:
                rivals = [q for q in others if _rivals(geo, e, q)]
            for q in rivals:
                mine.add(q.id)
                self.pairs[q.id].add(rid)
            self.by_module.setdefault(e.module, {})[rid] = e
        return requests

    def forget(self, ids) -> None:
        """Requests that left the state (the engine retires them)."""
        for rid in list(ids):
            if rid not in self.seen:
                continue
            self.seen.discard(rid)
            for other in self.pairs.pop(rid, ()):
                self.pairs[other].discard(rid)
            for group in self.by_module.values():
                group.pop(rid, None)

    def count(self, entry: RequestRecord, requests: Mapping[str, RequestRecord]) -> int:
        return sum(1 for r in self.pairs.get(entry.id, ()) if requests[r].status is Status.QUEUED)


def retired(memo: dict, ids) -> None:
    """Tell the caller's memo that requests left the state."""
    ids = list(ids)
    clashes = memo.get(_CLASHES)
    if clashes is not None:
        clashes.forget(ids)
    forget(memo, ids)


_CLASHES = "policy clashes"   # the policy's part of the caller's memo


def cost(state: State, commitment: Commitment, clashes: int, weight: float = CONTENTION_WEIGHT) -> float:
    """What the policy minimises within a module: the move's time, less
    ``weight`` per clashing request of another module (``clashes``, from
    :func:`contention`)."""
    return path_time(state.profile, commitment.chain[-1][1]) - weight * clashes


def startable(state: State, geo: Geometry, vid: str, now: float, sweeps: dict | None = None,
              memo: dict | None = None) -> bool:
    """The committed move is free in its IN_PROGRESS perspective (§3.3.2).

    ``sweeps``: scheduler.placements', for this ``now``. ``memo`` (the
    caller's, kept across cycles): per waiting move, the module that stood
    in its way when last asked. A move waits cycle after cycle, most often
    for the same module; while that module alone still stands in the way,
    the move is not free in the whole world either (a path free of every
    placed module is free of each), and the rest of the world need not be
    built (geometry's ``obstruction``, where it has one)."""
    mv = state.moves[vid]
    witnesses = memo.setdefault(_WITNESSES, {}) if memo is not None and hasattr(geo, "obstruction") else None
    if witnesses is not None:
        seen = witnesses.get(vid)
        if seen is not None:
            w, was = seen
            pl = placement(state, w, Perspective.IN_PROGRESS, now, considered=mv, sweeps=sweeps)
            if pl == was:   # where it stood in the way last time: the same question, the same answer
                return False
            if not geo.obstruction(mv.module, mv.path, {w: pl})[0]:
                witnesses[vid] = (w, pl)
                return False
    world = placements(state, Perspective.IN_PROGRESS, now, considered=mv, exclude=mv.module, sweeps=sweeps)
    if witnesses is None:
        return geo.path_free(mv.module, mv.path, world)
    free, w = geo.obstruction(mv.module, mv.path, world)   # one pass: free, and if not, what is in the way
    if len(witnesses) >= 4096:
        witnesses.clear()
    if w is None:
        witnesses.pop(vid, None)
    else:
        witnesses[vid] = (w, world[w])
    return free


_WITNESSES = "policy start witnesses"   # the policy's part of the caller's memo: move -> (module in its way, where)


def judge(state: State, geo: Geometry, rid: str, now: float) -> Action:
    """What happens to a request awaiting a verdict: illegal or immediate."""
    e = state.requests[rid]
    if e.reason:
        return Action("RejectRequest", request=rid, reason=e.reason)
    c = find_commitment(state, geo, rid, now)
    if isinstance(c, Blocked):
        return Action("RejectRequest", request=rid, reason=c.reason)
    return Action("CommitMove", request=rid, commitment=c)


def enabled_actions(state: State, geo: Geometry, now: float, patience: int | None = None) -> list[Action]:
    """Every scheduler action enabled now, each with its parameters.
    ``patience``: with the ageing rule (aged_first); None: the paper's pure
    availability rule (§3.2; the spec's Ageing FALSE)."""
    out = [judge(state, geo, rid, now) for rid in state.inbox]
    out += [Action("StartMove", move=vid) for vid, mv in state.moves.items()
            if mv.started is None and startable(state, geo, vid, now)]
    commits = [(e, c) for e in state.queued() if (c := committable(state, geo, e.id, now)) is not None]
    oldest: dict[str, RequestRecord] = {}
    for e, _ in commits:   # queued() is oldest first
        oldest.setdefault(e.module, e)
    for e, c in commits:
        o = oldest[e.module]
        if patience is None or aged_first(e, o, patience):
            out.append(Action("CommitMove", request=e.id, commitment=c, passes=o.id if o.id != e.id else None))
    return out


def committable(state: State, geo: Geometry, rid: str, now: float) -> Commitment | None:
    """What a queued request would commit now (§3.3.1), if it may be served
    now (its queue is the one serviced, its module has no planned move)."""
    e = state.requests[rid]
    if e.status is not Status.QUEUED or rid not in state.serviceable(e.module) \
            or state.modules[e.module].move is not None:
        return None
    c = find_commitment(state, geo, rid, now)
    return None if isinstance(c, Blocked) else c


def apply(state: State, action: Action, now: float, geo: Geometry) -> Step:
    if action.name == "RejectRequest":
        return reject_request(state, action.request, action.reason, now)
    if action.name == "CommitMove":
        step = commit_move(state, action.request, action.commitment, now, geo)
        if step.enabled and action.passes is not None:   # ageing: the older request it went before
            step = replace(step, state=passed_over(step.state, action.passes))
        return step
    if action.name == "StartMove":
        return start_move(state, action.move, True, now)
    raise InternalError(f"unknown action {action.name}")


def advance(state: State, geo: Geometry, now: float, limit: int = 100_000, memo: dict | None = None,
            choose: Callable[[list[tuple[RequestRecord, Commitment]]], int] | None = None, window: int = WINDOW,
            patience: int = PATIENCE, weight: float = CONTENTION_WEIGHT, defer: bool = False,
            budget: int | None = None, observe: Callable[[str, Step], None] | None = None) -> Step:
    """Take enabled actions by the policy until none is left (one control cycle).

    ``memo``: the caller's dict, kept across cycles, for find_commitment's
    time-independent answers (search.Answers), the modules in the way of
    waiting moves (startable) and the clash index; None: every question
    asked afresh (the same decisions, slower). ``choose`` (for experiments): given each
    module's choice, in the policy's order, the index of the one to commit;
    by default the first that starts now, else the first. ``window``: how
    many requests that can start now are compared per module (1: the oldest
    of them, else the oldest committable: service in order). ``patience``
    and ``weight`` (for experiments): PATIENCE and CONTENTION_WEIGHT.
    ``defer`` (with a memo): queued requests' displacement searches are left
    to the caller (search.find_commitment); until their answers come back
    those requests wait, and the cycle costs what steps 1 and 2 cost.
    ``budget`` (with a memo): at most this many questions asked afresh per
    cycle, and one commit (its starts follow at once); a module whose
    requests would need more questions waits for the next cycle
    (:func:`behind` says so, as it does after a commit), and the next cycle
    begins with it, so every module gets its turn however busy the others
    are. A cycle so costs a bounded amount whatever the backlog, and what it
    leaves is done one tick later. ``observe`` (for the conformance
    check): called with each action's name and step as it is taken, so that
    every action of the deployed policy can be checked against the spec."""
    events: list[Event] = []
    commands: list[Execute] = []
    clashes = memo.setdefault(_CLASHES, Clashes()) if memo is not None else Clashes()
    sweeps: dict = {}   # the rest of every move in progress at now, asked once per cycle
    # Committed moves found not free stay so for the rest of the cycle: a
    # commit gives its moves a lower precedence than every move already
    # committed, so they stand in no earlier move's IN_PROGRESS world where
    # they stood before, and a start replaces a module standing at its
    # path's start by the sweep of that path (a world only grows).
    held: set[str] = set()
    limit_at = asked_afresh(memo) + budget if memo is not None and budget is not None else None
    if memo is not None:
        memo.pop(_MORE, None)
    committed = False

    def take(name: str, step: Step) -> State:
        if not step.enabled:   # the policy chose only enabled actions: a bug if not
            raise InternalError(f"the policy took an action that is not enabled: {step.why}")
        if observe is not None:
            observe(name, step)
        events.extend(step.events)
        commands.extend(step.commands)
        return step.state

    for _ in range(limit):
        if state.inbox:
            verdict = judge(state, geo, state.inbox[0], now)
            state = take(verdict.name, apply(state, verdict, now, geo))
            continue
        ahead = sorted((mv for mv in state.moves.values() if mv.started is None and mv.id not in held),
                       key=lambda mv: (-mv.precedence, mv.rank))
        first = None
        for mv in ahead:
            if startable(state, geo, mv.id, now, sweeps, memo):
                first = mv.id
                break
            held.add(mv.id)
        if first is not None:
            state = take("StartMove", start_move(state, first, True, now))
            continue
        if committed and limit_at is not None:   # the budget's one commit is made: the next is the next cycle's
            memo[_MORE] = True
            break
        state, options = _committable(state, geo, now, memo, window, defer, limit_at)
        if not options:
            break
        index = clashes.update(geo, state.requests) if weight else {}
        picks = [_pick(state, opts, lambda e: clashes.count(e, index), window, patience, weight)
                 for opts in options.values()]
        if choose is None:
            e, c = next((p for p in picks if p[1].start_now), picks[0])
        else:
            e, c = picks[choose(picks)]
        oldest = options[e.module][0][0]
        commit = Action("CommitMove", request=e.id, commitment=c, passes=oldest.id if oldest.id != e.id else None)
        state = take("CommitMove", apply(state, commit, now, geo))
        committed = True
    return Step(state, tuple(events), tuple(commands))


Choice = tuple[RequestRecord, Commitment]


def behind(memo: dict) -> bool:
    """The last cycle left work for the next (advance's budget): requests
    unexamined, or a commit after its one."""
    return memo.get(_CURSOR) is not None or _MORE in memo


_CURSOR = "policy cursor"   # the policy's part of the caller's memo: the module the budget stopped at
_MORE = "policy more"       # ... and whether it stopped after its one commit


def _committable(state: State, geo: Geometry, now: float, memo: dict | None, window: int, defer: bool = False,
                 limit_at: int | None = None) -> tuple[State, dict[str, list[Choice]]]:
    """Per idle module, those requests of its serviceable
    queue that can be committed now, oldest first, up to its first
    ``window`` that can start now (modules ordered by their oldest such
    request); what the others found they wait for is noted on them. Busy
    modules and queues that may not be serviced are passed over without a
    look at their requests: what those wait for is derived
    (State.waiting_reason), so a cycle costs what the idle modules' windows
    cost, not the length of every queue.

    ``limit_at``: once the memo has counted this many questions asked
    afresh, only kept answers are used; a module with a request that would
    need a new one offers nothing this time, and the memo's cursor names
    the first such module, where the next call begins, and which it looks
    at whole, whatever the budget, so every module gets its turn even while
    the world keeps changing (the order of the modules looked at changes
    nothing else: the choices are ordered by their requests' age). A
    module whose oldest committable request may be one still being
    searched for (``defer``) offers nothing until the answer is back: the
    ageing rule counts the passes of the oldest committable request, so it
    must be known before a younger one goes first."""
    out: dict[str, list[Choice]] = {}
    notes: dict[str, tuple[str, tuple[str, ...]]] = {}
    order: list[str] | dict = state.modules
    cursor = None
    if limit_at is not None:
        cursor = memo.pop(_CURSOR, None)
        if cursor in state.modules:
            order = list(state.modules)
            k = order.index(cursor)
            order = order[k:] + order[:k]
    for mid in order:
        u = state.modules[mid]
        if u.move is not None:
            continue
        starting, whole = 0, mid == cursor
        for rid in state.serviceable(mid):
            if starting >= window:   # this module's choice is made
                break
            e = state.requests[rid]
            c = find_commitment(state, geo, rid, now, memo, defer,
                                fresh=whole or limit_at is None or asked_afresh(memo) < limit_at)
            if c is None:   # the budget is spent: this module's turn is the next cycle's
                out.pop(mid, None)
                memo.setdefault(_CURSOR, mid)
                break
            if isinstance(c, Blocked):
                notes[rid] = (c.reason, c.blockers)
                if c.searching and mid not in out:   # it may be the oldest committable: wait for it
                    break
                continue
            out.setdefault(mid, []).append((e, c))
            if c.start_now:
                starting += 1
    ordered = dict(sorted(out.items(), key=lambda kv: kv[1][0][0].seq))
    return note_waiting(state, notes), ordered


def _pick(state: State, options: list[Choice], clashes: Callable[[RequestRecord], int], window: int,
          patience: int, weight: float) -> Choice:
    """A module's choice among its committable requests (oldest first): the
    oldest once passed over ``patience`` times (aged_first); else the
    cheapest that can start now, else the cheapest (the oldest on ties;
    window 1: the oldest)."""
    oldest = options[0][0]
    allowed = [p for p in options if aged_first(p[0], oldest, patience)]
    pool = [p for p in allowed if p[1].start_now] or allowed
    if window == 1:
        return pool[0]
    return min(pool, key=lambda p: cost(state, p[1], clashes(p[0]), weight))
