"""Finding what to commit for a request: the three steps of §3.3.1.

1. A path in the COMMITTED perspective: commit it and start it now.
2. Else a path in the STATIC perspective: commit it; it starts later.
3. Else, unless the request is non_disturbing, the displacement search: a
   depth-first tree without backtracking whose nodes are (module,
   destination) and whose children are the idle modules obstructing the
   node's path. A node's path is one around everybody if there is one;
   else the lowest path (retract to the cable edge, across, extend:
   geometry.route), which sweeps a subset of what any path would and so
   displaces the fewest and leaves them the most room; once its children
   are at their new places, the node moves by the fastest path in that
   world, if there is one (the places chosen after it keep clear of that
   path too). A child's
   destination clears the swept paths of the whole tree so far (so the
   moves of one cascade may run in any order) and the modules that cannot
   be displaced, and the child can reach it around those: of such places,
   the one whose way there displaces the fewest others, then the nearest,
   retracting along its own cable first (geometry.displacement). The
   children go farthest displacement first: a module that must travel far
   (typically past a neighbour on its own cable edge, which it cannot pass)
   takes the nearer ones along as its own children, where the nearer one,
   moved first, would have stood in its way. Ties go by module order; a
   child with no place at all fails the node at once.
   Modules of finished subtrees stand at their new places, ancestors where
   they are now. Post-order gives the moves. Only modules with no planned
   move, not owned by another process, may be displaced (§3.3.1).

The search only *finds* a :class:`~tether.model.scheduler.Commitment`; the
action that commits it is :func:`tether.model.scheduler.commit_move`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from tether.model.attributes import Attribute
from tether.model.cspace import Placement, Stand, Sweep
from tether.model.planner import PlanStatus
from tether.model.geometry import ContourGeometry, Geometry, Scope
from tether.model.scheduler import Commitment, RequestRecord, Perspective, State, earlier_ownership, placements
from tether.model.world import Point


@dataclass(frozen=True, slots=True)
class Blocked:
    """No commitment now, and why: the reason and the modules (or owner) in the way."""

    reason: str
    blockers: tuple[str, ...] = ()
    static: bool = False           # decided in the STATIC world alone (so it does not change with time)
    searching: bool = False        # not decided yet: its displacement search is out (find_commitment's defer)


SEARCHING = "looking for modules to displace"   # a deferred search's reason, after step 2's


@dataclass(frozen=True, slots=True)
class Search:
    """A displacement search (§3.3.1 step 3) left to the caller: what
    find_commitment would have searched for request ``rid`` in ``state``.
    :func:`search` answers it (pure; any thread, with a geometry of its own),
    :func:`answered` hands the answer back."""

    rid: str
    seq: int
    state: State
    now: float


@dataclass(frozen=True, slots=True)
class Found:
    """A :class:`Search`'s answer, with what it depends on (None: every module)."""

    job: Search
    result: Commitment | Blocked
    scope: Scope | None


def find_commitment(state: State, geo: Geometry, rid: str, now: float, memo: dict | None = None,
                    defer: bool = False, fresh: bool = True) -> Commitment | Blocked | None:
    """What §3.3.1 commits for request rid now, or why nothing.

    ``memo`` (optional, the caller's, kept across control cycles) remembers
    the answers found in the STATIC world alone, without step 1 (refusals,
    and what the displacement search commits; :class:`Answers`): the same
    question in a world that differs in nothing the answer depends on gets
    the same answer without a new search.

    ``defer`` (with a memo): when steps 1 and 2 find nothing, the
    displacement search is not run here but left to the caller (a
    :class:`Search`, from :func:`searches`), and the request is Blocked
    with ``searching`` set until the answer comes back (:func:`answered`)
    and is confirmed for the world of the moment, like any kept answer.
    A control cycle so costs what steps 1 and 2 cost, however long a
    search takes: the daemon runs searches off its control loop.

    ``fresh`` False (with a memo): only a kept answer is given; None when
    there is none (the question would need asking afresh). Every question
    asked afresh is counted in the memo (:func:`asked_afresh`).
    """
    if memo is None:
        return _find(state, geo, rid, now)
    book = memo.get(_ANSWERS)
    if book is None:
        book = memo[_ANSWERS] = Answers()
    e = state.requests[rid]
    hit = book.get(state, geo, e)
    if hit is not None:
        return hit
    if not fresh:
        return None
    book.fresh += 1
    result, scope = _find_scoped(state, geo, rid, now, cascade=not defer)
    if isinstance(result, Blocked) and result.searching:
        book.ask(Search(rid, e.seq, state, now))
    if _keepable(result):
        book.put(state, e, result, scope)
    return result


def _find_scoped(state: State, geo: Geometry, rid: str, now: float,
                 cascade: bool = True) -> tuple[Commitment | Blocked, Scope | None]:
    """_find, with what its answer depends on (None: every module, or a
    geometry that notes nothing)."""
    scope = Scope() if isinstance(geo, ContourGeometry) else None
    result = _find(state, geo.scoped(scope) if scope is not None else geo, rid, now, cascade)
    return result, None if scope is None or scope.whole else scope


def _keepable(result: Commitment | Blocked) -> bool:
    """An answer found in the STATIC world alone (no time in it): a
    displacement cascade, or a static refusal."""
    return result.step == 3 if isinstance(result, Commitment) else result.static


def asked_afresh(memo: dict) -> int:
    """How many questions find_commitment has asked afresh with this memo."""
    book = memo.get(_ANSWERS)
    return book.fresh if book is not None else 0


def search(job: Search, geo: Geometry) -> Found:
    """Run a deferred search: find_commitment's answer for the job's request
    in the job's state, with what it depends on. Pure: it reads the job and
    ``geo`` only (give each thread a geometry of its own: its memo is not
    shared)."""
    return Found(job, *_find_scoped(job.state, geo, job.rid, job.now))


def searches(memo: dict) -> list[Search]:
    """The searches left to the caller since it last asked, oldest first."""
    book = memo.get(_ANSWERS)
    return book.take() if book is not None else []


def asking(memo: dict) -> bool:
    """Some search has been left to the caller and not taken yet."""
    book = memo.get(_ANSWERS)
    return book is not None and bool(book.asked)


def wanted(memo: dict, job: Search) -> bool:
    """The job's answer is still wanted: its request is open, and no newer
    world has asked again (then the newer job's answer is the one needed)."""
    book = memo.get(_ANSWERS)
    return book is not None and book.out.get(job.rid) is job


def answered(memo: dict, state: State, found: Found) -> bool:
    """A deferred search's answer, kept like any other (confirmed for the
    world of the moment before it is used). False: it was no longer wanted."""
    job = found.job
    if not wanted(memo, job):
        return False
    book = memo[_ANSWERS]
    del book.out[job.rid]
    e = state.requests.get(job.rid)
    if e is None or e.seq != job.seq or not _keepable(found.result):
        return False
    book.put(job.state, e, found.result, found.scope)
    return True


def answer_now(memo: dict, state: State, geo: Geometry) -> int:
    """Run every search asked for and still wanted, here and now, and hand
    the answers back (an offline driver's way, or a check's; the daemon runs
    them on its worker); how many were kept."""
    return sum(answered(memo, state, search(job, geo)) for job in searches(memo) if wanted(memo, job))


def forget(memo: dict, ids) -> None:
    """Requests that left the state: their answers go (the caller's memo)."""
    book = memo.get(_ANSWERS)
    if book is not None:
        for rid in ids:
            book.entries.pop(rid, None)
            book.out.pop(rid, None)
            book.asked.pop(rid, None)


_ANSWERS = "find_commitment answers"   # their part of the caller's memo


@dataclass(slots=True)
class _Answer:
    seq: int                       # the request's (an id may be given again once its request has gone)
    result: Commitment | Blocked
    places: tuple                  # Answers.world() when it was found (or last confirmed)
    scope: Scope | None            # what it depends on; None: every module


class Answers:
    """find_commitment's answers found in the STATIC world alone, kept
    across control cycles: the last one of every open request that has one.

    Such an answer (a refusal found without step 1, or a displacement
    cascade, §3.3.1 step 3) depends on no time: only on where the
    modules rest or are headed, which have planned moves and who owns them
    (:meth:`world`, one entry per module), through what the search asked
    of geometry. With the contour geometry the search notes, in a
    :class:`~tether.model.geometry.Scope`, the stretches of each planning
    module's axis its answers depend on: a module that changed since (a
    move committed or finished, an owner gained or lost) matters only if
    it is one of the planning modules, or if, where it was or where it is
    now, its notch meets one of those stretches. Otherwise every answer of
    the search, and so its result, is the same to the last bit, and it is
    confirmed for the new world without a search. With another geometry
    (the grid of the conformance tests) any change of any module sends the
    request to a new search.

    The world is computed once per state (by the identity of its module
    and move maps, which every action that changes either replaces), not
    once per question; entries go when their requests retire (:func:`forget`)."""

    def __init__(self) -> None:
        self.entries: dict[str, _Answer] = {}
        self.out: dict[str, Search] = {}     # rid -> the search whose answer is wanted (defer)
        self.asked: dict[str, Search] = {}   # ... of those, the ones the caller has not taken yet
        self.fresh = 0                        # questions asked afresh (not answered from here)
        self._diffs: tuple = (None, {})       # the world, and per earlier world: _changes()
        self.ids: tuple[str, ...] = ()
        self.places: tuple = ()
        self._seen: tuple = (None, None)   # the module and move maps self.places was computed for

    def world(self, state: State) -> tuple:
        """Per module (in state order): where it rests, its owner, and where
        its planned move ends (None: it has none). The same tuple object
        while nothing in it changes."""
        if self._seen[0] is state.modules and self._seen[1] is state.moves:
            return self.places
        moves = state.moves
        places = tuple((u.at, u.owner, moves[u.move].path[-1] if u.move is not None else None)
                       for u in state.modules.values())
        if places != self.places:
            self.places, self.ids = places, tuple(state.modules)
        self._seen = (state.modules, state.moves)
        return self.places

    def get(self, state: State, geo: Geometry, e: RequestRecord) -> Commitment | Blocked | None:
        entry = self.entries.get(e.id)
        if entry is None or entry.seq != e.seq:
            return None
        if type(entry.result) is Blocked and entry.result.searching and e.id not in self.out:
            return None   # its search came back with nothing to keep: ask again
        places = self.world(state)
        if entry.places is places:
            return entry.result
        scope = entry.scope
        if scope is None or len(entry.places) != len(places):
            return None
        for mid, was, now in self._changes(entry.places, places):
            if mid in scope.modules or geo.depends(scope, mid, _rest(was)) or geo.depends(scope, mid, _rest(now)):
                return None
        entry.places = places
        return entry.result

    def _changes(self, old: tuple, places: tuple) -> list[tuple[str, tuple, tuple]]:
        """The modules whose entries differ between two worlds, with both
        entries; once per world that answers were kept in (confirmed answers
        share their world), not once per answer."""
        if self._diffs[0] is not places:
            self._diffs = (places, {})
        found = self._diffs[1].get(id(old))
        if found is None or found[0] is not old:
            changed = [(mid, was, now) for mid, was, now in zip(self.ids, old, places)
                       if was is not now and was != now]
            found = self._diffs[1][id(old)] = (old, changed)   # old kept: its id is not given again meanwhile
        return found[1]

    def put(self, state: State, e: RequestRecord, result: Commitment | Blocked, scope: Scope | None) -> None:
        self.entries[e.id] = _Answer(e.seq, result, self.world(state), scope)

    def ask(self, job: Search) -> None:
        self.asked.pop(job.rid, None)   # a newer question goes to the back
        self.out[job.rid] = self.asked[job.rid] = job

    def take(self) -> list[Search]:
        jobs, self.asked = list(self.asked.values()), {}
        return jobs


def _rest(place: tuple) -> Point:
    """Where a module stands in the STATIC perspective, from its world() entry."""
    at, _, end = place
    return at if end is None else end


def _find(state: State, geo: Geometry, rid: str, now: float, cascade: bool = True) -> Commitment | Blocked:
    e = state.requests[rid]
    u = state.modules[e.module]
    if u.move is not None:
        return Blocked(f"module {e.module} is busy with move {u.move}", (e.module,))
    if u.owner is not None and u.owner != e.process:
        return Blocked(f"module {e.module} is owned by {u.owner}", (f"owner {u.owner}",))
    earlier = earlier_ownership(state, e)
    if earlier:
        # Not remembered as a time-independent refusal: the earlier request's
        # completion need not change anything the memo's fingerprint sees.
        why = (f"{e.process}'s earlier ownership request {', '.join(earlier)} for module {e.module} "
               "has not taken effect yet")
        return Blocked(f"immediate move cannot start now: {why}" if e.has(Attribute.IMMEDIATE) else why, earlier)
    straight = e.has(Attribute.STRAIGHT_LINE)
    # Step 2's world is step 1's with less in it (a module sweeping its path
    # also covers its destination), so when step 2 finds nothing neither can
    # step 1. Asking step 2 first skips step 1's time-dependent world for a
    # blocked request; what is committed is exactly what steps 1, 2, 3 in
    # that order would commit.
    static = placements(state, Perspective.STATIC, now)
    second = geo.plan(e.module, u.at, e.to, _without(static, e.module), straight)
    if second.found:
        first = geo.plan(e.module, u.at, e.to, placements(state, Perspective.COMMITTED, now, exclude=e.module),
                         straight)
        if first.found:
            return Commitment(((e.module, first.path),), start_now=True, step=1)
        if e.has(Attribute.IMMEDIATE):
            return Blocked(f"immediate move cannot start now: {first.reason}", first.blockers)
        return Commitment(((e.module, second.path),), start_now=False, step=2)
    if e.has(Attribute.IMMEDIATE):
        return Blocked(f"immediate move cannot start now: {second.reason}", second.blockers, static=True)
    if e.has(Attribute.NON_DISTURBING) or second.status is PlanStatus.OUTSIDE:
        return Blocked(second.reason or "no path", second.blockers, static=True)
    if not cascade:   # left to the caller (find_commitment's defer)
        return Blocked(f"{second.reason or 'no path'}; {SEARCHING}", second.blockers, static=True, searching=True)
    return _Cascade(state, geo, e, static).run(straight, second)


def _without(pl: dict[str, Placement], mid: str) -> dict[str, Placement]:
    return {k: v for k, v in pl.items() if k != mid}


class _Cascade:
    """One displacement search (§3.3.1 step 3); holds the tree while it grows."""

    def __init__(self, state: State, geo: Geometry, entry: RequestRecord, static: dict[str, Placement]) -> None:
        self.state, self.geo, self.entry, self.static = state, geo, entry, static
        self.tree: set[str] = {entry.module}
        self.done: dict[str, Point] = {}
        self.chain: list[tuple[str, tuple[Point, ...]]] = []
        self.reserved: list[tuple[str, Sweep]] = []   # every path of the tree so far
        self.order = {mid: k for k, mid in enumerate(state.modules)}

    def run(self, straight: bool, direct) -> Commitment | Blocked:
        path = self.visit(self.entry.module, self.entry.to, straight, direct)
        if isinstance(path, Blocked):
            return replace(path, static=True)
        self.chain.append((self.entry.module, path))
        return Commitment(tuple(self.chain), start_now=False, step=3)

    def world(self, exclude: str) -> dict[str, Placement]:
        """STATIC, with the modules of finished subtrees at their new places."""
        return {k: (Stand(self.done[k]) if k in self.done else v) for k, v in self.static.items() if k != exclude}

    def displaceable(self, mid: str) -> bool:
        u = self.state.modules[mid]
        return (mid not in self.tree and u.move is None
                and (u.owner is None or u.owner == self.entry.process))

    def fixed(self, world: dict[str, Placement]) -> dict[str, Placement]:
        """The part of a world that may not be displaced (spec: Fixed)."""
        return {k: v for k, v in world.items() if not self.displaceable(k)}

    def why_fixed(self, mid: str) -> str:
        """Why a module may not be displaced for this request (§3.3.1)."""
        u = self.state.modules.get(mid)
        if u is None:
            return f"{mid} is unknown"
        if mid in self.tree:
            return f"{mid} is moved by this request already"
        if u.move is not None:
            return f"{mid} has a planned move"
        return f"{mid} is owned by {u.owner}"

    def unhelped(self, direct, around) -> str:
        """The reason when even displacing every module that may be displaced
        leaves no path: what is in the way, and why it cannot be moved."""
        why = "; ".join(self.why_fixed(b) for b in around.blockers)
        if not why:
            return f"{direct.reason}; no displacement helps: {around.reason}"
        if around.reason == direct.reason:
            return f"{direct.reason}, which cannot be displaced: {why}"
        return f"{direct.reason}; no displacement helps: {around.reason} ({why})"

    def destination(self, o: str) -> Point | None:
        """Where to displace o now (spec: DisplacementDestination)."""
        world = self.world(o)
        return self.geo.displacement(o, self.state.modules[o].at, world, self.reserved, self.fixed(world))

    def child_key(self, o: str, place: Point) -> tuple[float, int]:
        """Children's order: farthest displacement first, then module order (spec: ChildKey)."""
        at = self.state.modules[o].at
        return (-(abs(place[0] - at[0]) + abs(place[1] - at[1])), self.order[o])

    def visit(self, mid: str, goal: Point, straight: bool, direct=None) -> tuple[Point, ...] | Blocked:
        geo, at = self.geo, self.state.modules[mid].at
        world = self.world(mid)
        if direct is None:  # the root's was planned already (step 2, same world)
            direct = geo.plan(mid, at, goal, world, straight)
        if direct.found:
            self.reserved.append((mid, Sweep(direct.path)))
            return direct.path
        around, hit = geo.route(mid, at, goal, world, self.fixed(world), straight)
        if not around.found:
            return Blocked(self.unhelped(direct, around), around.blockers or direct.blockers)
        self.reserved.append((mid, Sweep(around.path)))
        children = sorted((o for o in hit if self.displaceable(o)), key=self.order.__getitem__)
        places: dict[str, Point | None] = {}
        if len(children) > 1:   # the order needs every child's place; one with none fails the node now
            for o in children:
                places[o] = self.destination(o)
                if places[o] is None:
                    return Blocked(f"{direct.reason}; no place to displace {o} to", (o,))
            children.sort(key=lambda o: self.child_key(o, places[o]))
        for k, o in enumerate(children):
            if not self.displaceable(o):   # joined the tree in an earlier child's subtree
                continue
            self.tree.add(o)
            # The first child's world is the one its place was found in.
            dest = places[o] if k == 0 and places else self.destination(o)
            if dest is None:
                return Blocked(f"{direct.reason}; no place to displace {o} to", (o,))
            sub = self.visit(o, dest, False)
            if isinstance(sub, Blocked):
                return sub
            self.chain.append((o, sub))
            self.done[o] = dest
        # Its children at their new places, the node moves by the planner's
        # (fastest) path in that world if there is one, kept clear by the
        # places chosen after it as by the lowest path's; the lowest path
        # only cleared the way (spec: Visit's chosen).
        world = self.world(mid)
        again = geo.plan(mid, at, goal, world, straight)
        if again.found:
            if again.path != around.path:
                self.reserved.append((mid, Sweep(again.path)))
            return again.path
        if geo.path_free(mid, around.path, world):
            return around.path
        return Blocked(f"{direct.reason}; displacement did not clear it: {again.reason}", again.blockers)
