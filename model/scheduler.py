"""The scheduler's state and actions (paper §3), as TLA+-style guarded steps.

Theory of operation. The state is a frozen value: per module its resting
position, owner, planned move and two request queues (owner / others,
§3.2); per request its record; the planned moves; the global precedence
index. Every action is a pure function ``action(state, ..., now) ->
Step`` that either is not enabled (``Step.enabled`` is False, with the
reason) or returns the new state, the trace events and the controller
commands it implies. The parameters are explicit, as in the spec: which
request, which move, which commitment (the chain of paths found by
:mod:`tether.model.search`). *Choosing* among enabled actions is the
policy's job (:mod:`tether.model.policy`), kept apart so the conformance
tests can enumerate every enabled action.

Where a module is, in each perspective (§3.2), is :func:`placements`: the
one function every action and check uses. IN_PROGRESS depends on the move
considered: committed moves of higher precedence sweep their path; those of
the same or lower precedence stand where they are.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING
from enum import Enum

from tether.model.attributes import Attribute, parse_attributes
from tether.model.events import Cancel, Commit, Complete, Event, Leave, Notify, Reject, Start, Submit
from tether.model.cspace import Placement, Stand, Sweep
from tether.model.kinematics import Profile, path_time, position_at, remaining_path
from tether.model.tolerance import same_point
from tether.model.world import Point, Request, Scenario

if TYPE_CHECKING:
    from tether.model.geometry import Geometry


class Status(str, Enum):
    PENDING = "pending"      # arrived, not yet judged (spec: in the inbox)
    QUEUED = "queued"
    COMMITTED = "committed"
    MOVING = "moving"
    DONE = "done"
    REJECTED = "rejected"
    CANCELLED = "cancelled"  # withdrawn before it was committed


class ModuleState(str, Enum):
    MOVING = "moving"
    COMMITTED = "committed"
    WAITING = "waiting"
    IDLE = "idle"


class Perspective(str, Enum):
    STATIC = "static"
    IN_PROGRESS = "in_progress"
    COMMITTED = "committed"


@dataclass(frozen=True, slots=True)
class Move:
    """A planned move: committed (``started`` is None) or in progress."""

    id: str
    request: str
    module: str
    path: tuple[Point, ...]
    precedence: int
    rank: int                      # position in its request's post-order cascade (0 first); informative
    predicted_start: float
    predicted_finish: float
    started: float | None = None

    def ahead_of(self, other: Move) -> bool:
        """True when this move must go before ``other`` should they conflict (§3.3.2).

        Only a strictly higher precedence counts: the moves of one cascade
        share theirs, and the displacement search keeps every destination
        off every path of its tree, so they may start in any order."""
        return self.precedence > other.precedence


@dataclass(frozen=True, slots=True)
class RequestRecord:
    """A request as the scheduler keeps it."""

    id: str
    seq: int
    process: str
    module: str
    to: Point
    attributes: frozenset[Attribute]
    names: tuple[str, ...]            # the attributes as submitted
    status: Status
    reason: str | None = None         # why rejected, or what it waits for
    blockers: tuple[str, ...] = ()    # modules (or an owner) it waits for
    moves: tuple[str, ...] = ()       # the moves committed for it
    passed: int = 0                   # times passed over as its module's oldest committable request (spec: requestAge)

    def has(self, attribute: Attribute) -> bool:
        return attribute in self.attributes


@dataclass(frozen=True, slots=True)
class ModuleRecord:
    """A module's scheduling record."""

    id: str
    at: Point                          # where it rests (where its move starts)
    owner: str | None = None
    move: str | None = None            # its planned move, committed or moving
    owner_queue: tuple[str, ...] = ()
    others_queue: tuple[str, ...] = ()


@dataclass(frozen=True, slots=True)
class State:
    modules: Mapping[str, ModuleRecord]
    requests: Mapping[str, RequestRecord]
    moves: Mapping[str, Move]
    profile: Profile
    precedence: int = 0               # the global index: the last one given out (§3.3.2)
    next_request: int = 1
    next_move: int = 1
    inbox: tuple[str, ...] = ()       # submitted, not yet judged
    left: frozenset[str] = frozenset()   # the processes that have left
    # placements()'s memo of the STATIC world: (modules, moves, placements),
    # valid while this state's module and move maps are those very objects
    # (every action that changes either replaces it). Carried by replace();
    # no part of the state's value.
    _static: tuple | None = field(default=None, compare=False, repr=False)

    # --- derived ------------------------------------------------------------

    def module_state(self, module: str) -> ModuleState:
        u = self.modules[module]
        if u.move is not None:
            return ModuleState.MOVING if self.moves[u.move].started is not None else ModuleState.COMMITTED
        return ModuleState.WAITING if self.serviceable(module) else ModuleState.IDLE

    def serviceable(self, module: str) -> tuple[str, ...]:
        """The queued requests for the module that may be serviced now (§3.2)."""
        u = self.modules[module]
        return u.owner_queue if u.owner is not None else u.others_queue

    def position(self, module: str, now: float) -> Point:
        u = self.modules[module]
        if u.move is not None:
            mv = self.moves[u.move]
            if mv.started is not None:
                return position_at(self.profile, mv.path, now - mv.started)
        return u.at

    def queued(self) -> list[RequestRecord]:
        """Every queued request, oldest first (from the queues: O(queued))."""
        return sorted((self.requests[r] for u in self.modules.values() for q in (u.owner_queue, u.others_queue)
                       for r in q), key=lambda e: e.seq)

    def waiting_reason(self, entry: RequestRecord) -> tuple[str, tuple[str, ...]]:
        """What a queued request waits for, and the modules (or owner) in the
        way. Derived where the module's state says it (busy with a move, owned
        by another process), so it is never stale; else what its last
        evaluation found."""
        u = self.modules.get(entry.module)
        if u is not None and u.move is not None:
            return f"module {u.id} is busy", (u.id,)
        if u is not None and entry.id not in self.serviceable(u.id):
            return f"module {u.id} is owned by {u.owner}", (f"owner {u.owner}",)
        return entry.reason or "waiting", entry.blockers


@dataclass(frozen=True, slots=True)
class Execute:
    """Controller command: run this buffered path for this module now."""

    module: str
    move: str
    path: tuple[Point, ...]


@dataclass(frozen=True, slots=True)
class Step:
    """The outcome of one action: a new state with what it emitted, or not enabled."""

    state: State
    events: tuple[Event, ...] = ()
    commands: tuple[Execute, ...] = ()
    enabled: bool = True
    why: str = ""


def disabled(state: State, why: str) -> Step:
    return Step(state, enabled=False, why=why)


WORLD = ""  # the request id of motions already under way when the scheduler starts


def initial_state(scenario: Scenario) -> State:
    """The scheduler's state for a scenario's world at time 0.

    A module given with the rest of a path is moving: it gets a move in
    progress since time 0, ahead of every request (precedence 0), which
    belongs to no request (``WORLD``).
    """
    modules, moves = {}, {}
    for m in scenario.modules:
        if m.path is None:
            modules[m.id] = ModuleRecord(m.id, m.at)
            continue
        vid = f"v0-{m.id}"
        t = path_time(scenario.profile, m.path)
        moves[vid] = Move(vid, WORLD, m.id, m.path, 0, 0, 0.0, t, started=0.0)
        modules[m.id] = ModuleRecord(m.id, m.at, move=vid)
    return State(modules=modules, requests={}, moves=moves, profile=scenario.profile)


# --- perspectives (§3.2) -----------------------------------------------------

def placements(state: State, perspective: Perspective, now: float, considered: Move | None = None,
               exclude: str | None = None, sweeps: dict[str, Sweep] | None = None) -> dict[str, Placement]:
    """Where every module (but ``exclude``) is taken to be in a perspective.

    ``sweeps`` (optional, the caller's, for this ``now`` only): the rest of
    each move in progress, by move id, computed once for many questions
    (a move in progress keeps its path and start)."""
    if perspective is Perspective.STATIC:   # no time in it: one world per module and move map
        memo = state._static
        if memo is None or memo[0] is not state.modules or memo[1] is not state.moves:
            memo = (state.modules, state.moves,
                    {mid: placement(state, mid, perspective, now) for mid in state.modules})
            object.__setattr__(state, "_static", memo)
        return {mid: pl for mid, pl in memo[2].items() if mid != exclude}
    return {mid: placement(state, mid, perspective, now, considered, sweeps)
            for mid in state.modules if mid != exclude}


def placement(state: State, module: str, perspective: Perspective, now: float, considered: Move | None = None,
              sweeps: dict[str, Sweep] | None = None) -> Placement:
    """Where one module is taken to be in a perspective (see :func:`placements`)."""
    u = state.modules[module]
    if u.move is None:
        return Stand(u.at)
    mv = state.moves[u.move]
    if perspective is Perspective.STATIC:
        return Stand(mv.path[-1])
    if mv.started is not None:
        sw = sweeps.get(mv.id) if sweeps is not None else None
        if sw is None:
            sw = Sweep(remaining_path(state.profile, mv.path, now - mv.started))
            if sweeps is not None:
                sweeps[mv.id] = sw
        return sw
    if perspective is Perspective.COMMITTED or (considered is not None and mv.ahead_of(considered)):
        return Sweep(mv.path)
    return Stand(u.at)


# --- legality (§3.2: illegal requests are discarded, never queued) ------------

def illegal(state: State, entry: RequestRecord, inside) -> str | None:
    """Why a request can never be served, or None. ``inside(module, at)`` is geometry's."""
    if entry.module not in state.modules:
        return f"unknown module {entry.module!r}"
    if not inside(entry.module, entry.to):
        return "destination outside the workspace"
    if entry.has(Attribute.RELEASE):
        u = state.modules[entry.module]
        acquiring = any(e.process == entry.process and e.module == entry.module and e.has(Attribute.ACQUIRE)
                        and e.status in (Status.QUEUED, Status.COMMITTED, Status.MOVING)
                        for e in state.requests.values())
        if u.owner != entry.process and not acquiring:
            return f"release of module {entry.module!r} by process {entry.process!r}, which neither owns it nor has asked for it"
    return None


def ownership_order(state: State, module: str) -> tuple[RequestRecord, ...]:
    """The queued and planned acquire and release requests for the module,
    in the order they were sent (pending, immediate ones are never in it).
    spec: ownershipOrder"""
    return tuple(sorted((e for e in state.requests.values()
                         if e.module == module and ownership(e)
                         and e.status in (Status.QUEUED, Status.COMMITTED, Status.MOVING)),
                        key=lambda e: e.seq))


def earlier_ownership(state: State, entry: RequestRecord) -> tuple[str, ...]:
    """For an acquire or release request, those of its process for its
    module sent before it and not yet done; () for any other request. A
    process's ownership requests take effect in the order it sent them:
    served before the acquire it follows, a release would change nothing
    and the acquire would then leave the module owned for good (§3.2).
    spec: the guard Ownership(r) => EarlierOwnership(r) = {}"""
    if not ownership(entry):
        return ()
    return tuple(e.id for e in ownership_order(state, entry.module)
                 if e.seq < entry.seq and e.process == entry.process)


def ownership(e: RequestRecord) -> bool:
    """spec: Ownership"""
    return e.has(Attribute.ACQUIRE) or e.has(Attribute.RELEASE)


# --- actions ---------------------------------------------------------------

def submit_request(state: State, request: Request, now: float, inside) -> Step:
    """A process's request arrives (environment). A legal request that is not
    immediate joins its module's owner queue if its process owns the module,
    else the others queue (§3.2); an illegal or immediate one waits, unqueued,
    for the daemon's verdict. ``inside(module, at)`` is geometry's.
    spec: SubmitRequest"""
    if request.process in state.left:
        return disabled(state, f"process {request.process} has left")
    rid = request.id
    if rid is None:
        n = state.next_request
        while f"r{n}" in state.requests:   # skip names clients chose themselves
            n += 1
        rid, state = f"r{n}", replace(state, next_request=n)
    elif rid in state.requests:
        return disabled(state, f"a request named {rid} exists already")
    attrs = parse_attributes(request.attributes)
    entry = RequestRecord(rid, state.next_request, request.process, request.module, request.to,
                  attrs if not isinstance(attrs, str) else frozenset(), tuple(request.attributes),
                  Status.PENDING, reason=attrs if isinstance(attrs, str) else None)
    if entry.reason is None:
        entry = replace(entry, reason=illegal(state, entry, inside))
    event = Submit(now, rid, request.process, request.module, request.to, tuple(request.attributes))
    base = replace(state, requests={**state.requests, rid: entry}, next_request=state.next_request + 1)
    if entry.reason is not None or entry.has(Attribute.IMMEDIATE):
        return Step(replace(base, inbox=state.inbox + (rid,)), (event,))
    u = state.modules[entry.module]
    if u.owner is not None and u.owner == entry.process:
        u = replace(u, owner_queue=u.owner_queue + (rid,))
        entry = replace(entry, status=Status.QUEUED)
    else:
        u = replace(u, others_queue=u.others_queue + (rid,))
        owned = u.owner is not None
        entry = replace(entry, status=Status.QUEUED,
                        reason=f"module {u.id} is owned by {u.owner}" if owned else None,
                        blockers=(f"owner {u.owner}",) if owned else ())
    return Step(replace(base, modules={**state.modules, u.id: u}, requests={**base.requests, rid: entry}), (event,))


def reject_request(state: State, rid: str, reason: str, now: float) -> Step:
    """The daemon discards a request that arrived illegal, or an immediate one
    that cannot start now (§3.1, §3.2); it is never queued. The policy gives
    the reason (for an immediate request: why step 1 found no path).
    spec: RejectRequest"""
    e = state.requests.get(rid)
    if e is None or e.status is not Status.PENDING or rid not in state.inbox:
        return disabled(state, f"request {rid} is not awaiting a verdict")
    if e.reason is None and not e.has(Attribute.IMMEDIATE):
        return disabled(state, f"request {rid} is legal and not immediate")
    return Step(_finish_request(state, e, Status.REJECTED, reason), (Reject(now, rid, reason),))


@dataclass(frozen=True, slots=True)
class Commitment:
    """What a commit fixes: the moves in post-order (displacements first, the
    request's own move last) and whether the last starts at once (§3.3.1 step 1)."""

    chain: tuple[tuple[str, tuple[Point, ...]], ...]
    start_now: bool
    step: int                      # which step of §3.3.1 found it: 1, 2 or 3


def commit_move(state: State, rid: str, commitment: Commitment, now: float, geo: Geometry) -> Step:
    """The daemon commits a request's moves, all with a new precedence (§3.3.1).

    The guard checks all that a commitment must be, whoever found it (the
    displacement search, or a trace being replayed): the request may be
    served now, every displaced module may be displaced, every path has at
    most three segments and starts where its module is, the last is the
    request's own and ends at its destination, and the moves are compatible
    with the planning state: each path free in the STATIC perspective with
    the moves before it in the chain done (post-order), and a move that
    starts at once free in the COMMITTED perspective (§3.3.1 step 1).
    ``geo`` answers the geometric questions. spec: CommitMove"""
    e = state.requests.get(rid)
    if e is None:
        return disabled(state, f"unknown request {rid}")
    immediate = e.has(Attribute.IMMEDIATE)
    if not ((e.status is Status.QUEUED and not immediate) or (e.status is Status.PENDING and immediate and rid in state.inbox)):
        return disabled(state, f"request {rid} is not waiting to be committed")
    if immediate and not commitment.start_now:
        return disabled(state, "an immediate request commits only a move that starts now")
    if not commitment.chain or commitment.chain[-1][0] != e.module:
        return disabled(state, "the commitment does not end with the request's own move")
    root = state.modules[e.module]
    if root.move is not None:
        return disabled(state, f"module {e.module} already has a planned move")
    if root.owner is not None and root.owner != e.process:
        return disabled(state, f"module {e.module} is owned by {root.owner}")
    if not immediate and rid not in state.serviceable(e.module):
        return disabled(state, f"request {rid} is not serviceable")
    earlier = earlier_ownership(state, e)
    if earlier:
        return disabled(state, f"{rid} must wait for {', '.join(earlier)}: "
                               "ownership requests take effect in the order sent")
    displaced: list[str] = []
    for mid, path in commitment.chain[:-1]:
        why = displacement_refusal(state, e, mid, displaced)
        if why:
            return disabled(state, why)
        displaced.append(mid)
    for mid, path in commitment.chain:
        if not same_point(path[0], state.modules[mid].at):
            return disabled(state, f"the path for {mid} does not start where it is")
    why = own_path_refusal(e, commitment.chain[-1][1]) or chain_refusal(state, commitment, now, geo)
    if why:
        return disabled(state, why)
    precedence = state.precedence - 1
    modules, moves = dict(state.modules), dict(state.moves)
    events: list[Event] = []
    commands: list[Execute] = []
    n = state.next_move
    # Predicted times (an explanation, a safe estimate): a move that waits can
    # start once every move planned before it has ended; the cascade's moves
    # run one after another in post-order.
    finish = max((mv.predicted_finish for mv in state.moves.values()), default=now)
    finish = max(finish, now)
    ids = []
    for rank, (mid, path) in enumerate(commitment.chain):
        vid = f"v{n}"
        n += 1
        started = now if (commitment.start_now and rank == len(commitment.chain) - 1) else None
        start = now if started is not None else finish
        mv = Move(vid, rid, mid, tuple(path), precedence, rank, start, start + path_time(state.profile, path), started)
        finish = mv.predicted_finish
        moves[vid] = mv
        modules[mid] = replace(modules[mid], move=vid)
        ids.append(vid)
        events.append(Commit(now, vid, rid, mid, mv.path, precedence, rank, mv.predicted_start, mv.predicted_finish))
        if started is not None:
            events.append(Start(now, vid, mid))
            commands.append(Execute(mid, vid, mv.path))
    status = Status.MOVING if commitment.start_now else Status.COMMITTED
    entry = replace(e, status=status, reason=None, blockers=(), moves=tuple(ids))
    root_u = modules[e.module]
    modules[e.module] = replace(root_u, owner_queue=_without(root_u.owner_queue, rid),
                              others_queue=_without(root_u.others_queue, rid))
    new = replace(state, modules=modules, moves=moves, requests={**state.requests, rid: entry},
                  precedence=precedence, next_move=n, inbox=_without(state.inbox, rid))
    return Step(new, tuple(events), tuple(commands))


MAX_SEGMENTS = 3   # §5: every destination is reachable with at most three segments


def chain_refusal(state: State, commitment: Commitment, now: float, geo: Geometry) -> str | None:
    """Why the commitment's moves would not keep the planning state
    consistent (§3.3), or None: a path of more than three segments; a path
    not free in the STATIC perspective once the moves before it in the
    chain are done (so it could never run); a move started at once that is
    not free in the COMMITTED perspective."""
    done: dict[str, Placement] = {}
    for mid, path in commitment.chain:
        if len(path) > MAX_SEGMENTS + 1:
            return f"the path of {mid} has {len(path) - 1} segments (at most {MAX_SEGMENTS})"
        world = {**placements(state, Perspective.STATIC, now, exclude=mid), **done}
        world.pop(mid, None)
        if not geo.path_free(mid, path, world):
            hits = ", ".join(geo.hits(mid, path, world)) or "the workspace edge"
            return (f"the path of {mid} is not free in the STATIC perspective (it hits {hits}): "
                    "a committed move must be eventually viable")
        done[mid] = Stand(path[-1])
    if commitment.start_now:
        mid, path = commitment.chain[-1]
        world = placements(state, Perspective.COMMITTED, now, exclude=mid)
        if not geo.path_free(mid, path, world):
            hits = ", ".join(geo.hits(mid, path, world)) or "the workspace edge"
            return (f"the move of {mid} starts at once but is not free in the COMMITTED perspective "
                    f"(it hits {hits}, §3.3.1 step 1)")
    return None


def displacement_refusal(state: State, e: RequestRecord, module: str, displaced: list[str]) -> str | None:
    """Why ``module`` may not be displaced for request ``e`` (§3.3.1: only
    modules with no planned move, not owned by another process; never for a
    non_disturbing request; once per cascade), or None."""
    u = state.modules.get(module)
    if u is None:
        return f"unknown module {module}"
    if e.has(Attribute.NON_DISTURBING):
        return f"a non_disturbing request displaced {module}"
    if module in displaced:
        return f"module {module} is displaced twice in one cascade"
    if u.move is not None:
        return f"module {module} is displaced but already has a planned move"
    if u.owner is not None and u.owner != e.process:
        return f"module {module}, owned by {u.owner}, is displaced for {e.process}"
    return None


def own_path_refusal(e: RequestRecord, path: tuple[Point, ...]) -> str | None:
    """Why ``path`` cannot be request ``e``'s own move (§3.1, §5), or None."""
    if len(path) > MAX_SEGMENTS + 1:
        return f"a path of {len(path) - 1} segments (at most {MAX_SEGMENTS})"
    if not same_point(path[-1], e.to):
        return f"the path ends at [{path[-1][0]:g}, {path[-1][1]:g}], not at the destination [{e.to[0]:g}, {e.to[1]:g}]"
    if e.has(Attribute.STRAIGHT_LINE) and len(path) > 2:
        return f"a straight_line request moved along {len(path) - 1} segments"
    return None


def start_move(state: State, vid: str, free: bool, now: float) -> Step:
    """The daemon starts a committed move whose path is free in its IN_PROGRESS
    perspective (§3.3.2); ``free`` is geometry's answer for that check.
    spec: StartMove"""
    mv = state.moves.get(vid)
    if mv is None or mv.started is not None:
        return disabled(state, f"move {vid} is not committed")
    if not free:
        return disabled(state, f"move {vid} is not free in its IN_PROGRESS perspective")
    t = path_time(state.profile, mv.path)
    moves = {**state.moves, vid: replace(mv, started=now, predicted_start=now, predicted_finish=now + t)}
    requests = dict(state.requests)
    e = requests.get(mv.request)
    if e is not None and e.module == mv.module and e.status is Status.COMMITTED:
        requests[e.id] = replace(e, status=Status.MOVING)
    new = replace(state, moves=moves, requests=requests)
    return Step(new, (Start(now, vid, mv.module),), (Execute(mv.module, vid, mv.path),))


def complete_move(state: State, vid: str, now: float) -> Step:
    """A motion finishes (environment): the module rests at its destination; for
    the request's own move, ownership is acquired or released and the process
    is notified (§3.1, §3.2). spec: CompleteMove"""
    mv = state.moves.get(vid)
    if mv is None or mv.started is None:
        return disabled(state, f"move {vid} is not in progress")
    modules = dict(state.modules)
    u = replace(modules[mv.module], at=mv.path[-1], move=None)
    moves = {k: v for k, v in state.moves.items() if k != vid}
    requests = dict(state.requests)
    e = requests.get(mv.request)
    events: list[Event] = []
    if e is None:  # a motion the world was already making
        modules[mv.module] = u
        precedence = state.precedence if any(m.request != WORLD for m in moves.values()) else 0
        return Step(replace(state, modules=modules, moves=moves, precedence=precedence),
                    (Complete(now, vid, mv.module, mv.path[-1], u.owner),))
    if e.module == mv.module:
        if e.has(Attribute.ACQUIRE) and e.process not in state.left:
            # The new owner's own requests for the module move to its owner queue.
            mine = tuple(r for r in u.others_queue if requests[r].process == e.process)
            u = replace(u, owner=e.process, owner_queue=_by_seq(requests, u.owner_queue + mine),
                        others_queue=tuple(r for r in u.others_queue if r not in mine))
        elif e.has(Attribute.RELEASE) and u.owner == e.process:
            u = replace(u, owner=None, others_queue=_by_seq(requests, u.others_queue + u.owner_queue), owner_queue=())
        requests[e.id] = replace(e, status=Status.DONE, reason=None, blockers=())
    modules[mv.module] = u
    events.append(Complete(now, vid, mv.module, mv.path[-1], u.owner))
    if e.module == mv.module and e.has(Attribute.NOTIFY):
        events.append(Notify(now, e.id, e.process))
    # Precedences are compared only among planned moves: with none left the
    # index starts afresh (spec: CompleteMove).
    precedence = state.precedence if moves and any(m.request != WORLD for m in moves.values()) else 0
    new = replace(state, modules=modules, moves=moves, requests=requests, precedence=precedence)
    return Step(new, tuple(events))


def cancel_request(state: State, rid: str, process: str, now: float) -> Step:
    """A process withdraws one of its requests that is not yet committed
    (environment): it leaves its queue, or the daemon's inbox. A committed
    request cannot be withdrawn: its moves are part of the consistent
    planning state that lets every committed move finish (§3.3); nor can
    another process's request. spec: CancelRequest"""
    e = state.requests.get(rid)
    if e is None:
        return disabled(state, f"no open request {rid}")
    if process in state.left:
        return disabled(state, f"process {process} has left")
    if e.process != process:
        return disabled(state, f"request {rid} is {e.process}'s, not {process}'s: only its process may cancel it")
    if e.status in (Status.COMMITTED, Status.MOVING):
        return disabled(state, f"request {rid} is {e.status.value}: a committed move cannot be cancelled, "
                               "the consistent planning state relies on it (§3.3)")
    if e.status not in (Status.PENDING, Status.QUEUED):
        return disabled(state, f"request {rid} is {e.status.value} already")
    return Step(_finish_request(state, e, Status.CANCELLED, f"cancelled by {process}"), (Cancel(now, rid, process),))


def aged_first(entry: RequestRecord, oldest: RequestRecord, patience: int) -> bool:
    """The ageing rule: once ``oldest`` (the oldest queued request for the
    module that could be committed now) has been passed over ``patience``
    times, it goes first; before that any committable request may.
    spec: AgedFirst"""
    return entry.id == oldest.id or oldest.passed < patience


def passed_over(state: State, rid: str) -> State:
    """A younger request of its module is committed while ``rid`` is the
    oldest that could have been (the count aged_first reads).
    spec: CommitMove's requestAge'"""
    e = state.requests[rid]
    return replace(state, requests={**state.requests, rid: replace(e, passed=e.passed + 1)})


def note_waiting(state: State, notes: Mapping[str, tuple[str, tuple[str, ...]]]) -> State:
    """Record what queued requests wait for, ``{rid: (reason, blockers)}``, in
    one copy of the requests (an explanation, not an action)."""
    changed = {rid: replace(state.requests[rid], reason=reason, blockers=blockers)
               for rid, (reason, blockers) in notes.items()
               if (state.requests[rid].reason, state.requests[rid].blockers) != (reason, blockers)}
    return replace(state, requests={**state.requests, **changed}) if changed else state


FINISHED = (Status.DONE, Status.REJECTED, Status.CANCELLED)


def retire(state: State, candidates: Iterable[str]) -> tuple[State, tuple[RequestRecord, ...]]:
    """Finished requests (done, rejected, cancelled) among ``candidates``
    leave the state, with the entries that left: the caller keeps them (the
    trace, the journal). The state so holds only what is open, whatever the
    length of the run, and the caller names what a step may have finished,
    so no step scans every request. A finished request some planned move
    still names (its own move done, a displacement of its cascade still
    running) stays until that move is gone. Not a spec action: the spec
    keeps every request, and no guard reads a finished one."""
    named = {mv.request for mv in state.moves.values()}
    gone = tuple(e for rid in dict.fromkeys(candidates) if (e := state.requests.get(rid)) is not None
                 and e.status in FINISHED and rid not in named)
    if not gone:
        return state, ()
    requests = dict(state.requests)
    for e in gone:
        del requests[e.id]
    return replace(state, requests=requests), gone


def leave_process(state: State, process: str, now: float) -> Step:
    """A process leaves (its session ends, or it dies): what it owned is
    released; its requests not yet committed are withdrawn (a Leave event,
    then a Cancel for each), and it may send no more. Its planned moves still finish (the planning state stays
    consistent), but an acquire among them no longer takes effect.
    spec: LeaveProcess"""
    if process in state.left:
        return disabled(state, f"process {process} has left already")
    modules = dict(state.modules)
    requests = dict(state.requests)
    events: list[Event] = [Leave(now, process)]
    for rid, e in sorted(state.requests.items(), key=lambda kv: kv[1].seq):
        if e.process == process and e.status in (Status.PENDING, Status.QUEUED):
            requests[rid] = replace(e, status=Status.CANCELLED, reason=f"process {process} left")
            events.append(Cancel(now, rid, process))
    for mid, u in state.modules.items():
        oq = tuple(r for r in u.owner_queue if requests[r].status is Status.QUEUED)
        xq = tuple(r for r in u.others_queue if requests[r].status is Status.QUEUED)
        if u.owner == process:
            modules[mid] = replace(u, owner=None, owner_queue=(), others_queue=_by_seq(requests, xq + oq))
        else:
            modules[mid] = replace(u, owner_queue=oq, others_queue=xq)
    new = replace(state, modules=modules, requests=requests, left=state.left | {process},
                  inbox=tuple(r for r in state.inbox if requests[r].status is Status.PENDING))
    return Step(new, tuple(events))


# --- helpers -----------------------------------------------------------------

def _by_seq(requests: Mapping[str, RequestRecord], queue: tuple[str, ...]) -> tuple[str, ...]:
    """A queue in the order its requests were sent (queues are sets in the
    spec; kept in order, the policy reads each module's oldest first)."""
    return tuple(sorted(queue, key=lambda r: requests[r].seq))


def _without(queue: tuple[str, ...], rid: str) -> tuple[str, ...]:
    if rid not in queue:
        return queue
    i = queue.index(rid)
    return queue[:i] + queue[i + 1:]


def _finish_request(state: State, e: RequestRecord, status: Status, reason: str | None) -> State:
    modules = state.modules
    if e.module in modules:
        u = modules[e.module]
        if e.id in u.owner_queue or e.id in u.others_queue:
            modules = {**modules, u.id: replace(u, owner_queue=_without(u.owner_queue, e.id),
                                            others_queue=_without(u.others_queue, e.id))}
    return replace(state, modules=modules, requests={**state.requests, e.id: replace(e, status=status, reason=reason)},
                   inbox=_without(state.inbox, e.id))

