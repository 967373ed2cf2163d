------------------------------ MODULE Workcell ------------------------------
(***************************************************************************)
(* The motion scheduler of the SMALL workcell (paper §3; docs/design.md).  *)
(*                                                                         *)
(* Geometry is abstracted to a Width x Height grid of cells: a module's    *)
(* footprint is one cell, its shadow the footprint plus the strip of cells *)
(* from it to the module's cable edge.  A path is a sequence of via points *)
(* (at most three rectilinear segments); the cells it sweeps are the       *)
(* shadows of every cell on it.  modulePos is a moving module's origin    *)
(* until its motion completes; it occupies the rest of its swept area      *)
(* meanwhile: its whole path, or with Stepping the cells still ahead of it *)
(* (AdvanceMove takes it one cell further), so that a move in progress     *)
(* frees what it has left behind, as the model's does in time.             *)
(*                                                                         *)
(* The planning operators (Shadow, Swept, PlanPath, DisplacementDestination*)
(* and the displacement search Visit) are deterministic, so that the grid  *)
(* geometry of the verification tooling (tether.verify.grid) can mirror   *)
(* them operator for operator; each says which function mirrors it.     *)
(*                                                                         *)
(* Next == Scheduler \/ Environment: the environment submits requests and  *)
(* advances and finishes motions; the daemon rejects, commits and starts.  *)
(* Fairness is on the daemon's actions only; liveness properties assume    *)
(* MotionsFinish.                                                          *)
(*                                                                         *)
(* Bounds live in the MC*.tla / *.cfg wrappers beside this file.           *)
(***************************************************************************)
EXTENDS Integers, Sequences, FiniteSets, TLC

CONSTANTS
    Width,        \* number of grid columns (x = 0 .. Width-1, east)
    Height,       \* number of grid rows (y = 0 .. Height-1, north)
    Module,       \* the modules: small positive integers (their order breaks ties in the displacement search)
    Cable,        \* Cable[m]: the workcell edge m's umbilical runs to, one of Edge
    InitPos,      \* InitPos[m]: m's cell in the initial state
    InitOwner,    \* InitOwner[m]: m's owner in the initial state, or NoProcess
    Process,      \* the client processes (strings)
    Request,      \* the potential requests: records [id, process, module, dest, attrs]
    Ageing,       \* TRUE: the ageing rule (AgedFirst); FALSE: the paper's pure availability rule
    Patience,     \* with Ageing: how often a module's oldest available request may be passed over before it goes first
    Reissue,      \* TRUE: a process may send a request again once it is done or rejected (to exhibit starvation)
    Leaving,             \* TRUE: a process may leave at any time (LeaveProcess)
    Cancelling,          \* TRUE: a process may withdraw a request not yet committed (CancelRequest)
    Stepping             \* TRUE: a motion advances cell by cell (AdvanceMove); FALSE: it completes in one step

Cell == (0 .. Width - 1) \X (0 .. Height - 1)
Edge == {"south", "north", "east", "west"}
Attribute == {"simple", "immediate", "notify", "non_disturbing",
              "acquire", "release", "straight_line"}
NoProcess == "nobody"
NoRequest == "none"
NoCell == <<-1, -1>>
RequestId == {r.id : r \in Request}
ReqOf(i) == CHOOSE r \in Request : r.id = i
Min(S) == CHOOSE x \in S : \A y \in S : x <= y
Abs(x) == IF x < 0 THEN -x ELSE x

ASSUME /\ Width \in Nat \ {0} /\ Height \in Nat \ {0}
       /\ Module \subseteq Nat
       /\ Cable \in [Module -> Edge]
       /\ InitPos \in [Module -> Cell]
       /\ InitOwner \in [Module -> Process \cup {NoProcess}]
       /\ \A r \in Request : /\ r.process \in Process /\ r.module \in Module
                             /\ r.attrs \subseteq Attribute /\ r.dest \in Int \X Int
       /\ \A r, q \in Request : r.id = q.id => r = q
       /\ Ageing \in BOOLEAN /\ Reissue \in BOOLEAN
       /\ Leaving \in BOOLEAN /\ Cancelling \in BOOLEAN /\ Stepping \in BOOLEAN
       /\ Patience \in Nat

-----------------------------------------------------------------------------
(***************************************************************************)
(* Geometry (docs/design.md §1-§3 on the grid).                                 *)
(*                                                                         *)
(* A module's frame: "depth" is its distance from its cable edge in cells, *)
(* "across" the coordinate along that edge.  Retracting (depth decreasing) *)
(* stays inside the module's own shadow, so it never collides.             *)
(***************************************************************************)

\* verify: grid.depth
Depth(m, c) ==
    CASE Cable[m] = "south" -> c[2]
      [] Cable[m] = "north" -> Height - 1 - c[2]
      [] Cable[m] = "west"  -> c[1]
      [] Cable[m] = "east"  -> Width - 1 - c[1]

\* verify: grid.across
Across(m, c) == IF Cable[m] \in {"south", "north"} THEN c[1] ELSE c[2]

\* The cell at (across a, depth d) in m's frame.  verify: grid.frame_cell
FrameCell(m, a, d) ==
    CASE Cable[m] = "south" -> <<a, d>>
      [] Cable[m] = "north" -> <<a, Height - 1 - d>>
      [] Cable[m] = "west"  -> <<d, a>>
      [] Cable[m] = "east"  -> <<Width - 1 - d, a>>

\* Footprint plus the cable strip to the edge.  verify: grid.shadow
Shadow(m, c) == {FrameCell(m, Across(m, c), d) : d \in 0 .. Depth(m, c)}

Between(i, j) == IF i <= j THEN i .. j ELSE j .. i

\* The cells of the rectilinear segment a -> b.  verify: grid.segment_cells
SegmentCells(a, b) ==
    IF a[1] = b[1] THEN {<<a[1], y>> : y \in Between(a[2], b[2])}
                   ELSE {<<x, a[2]>> : x \in Between(a[1], b[1])}

\* verify: grid.path_cells
PathCells(path) ==
    IF Len(path) = 1 THEN {path[1]}
    ELSE UNION {SegmentCells(path[i], path[i + 1]) : i \in 1 .. Len(path) - 1}

\* The cells m sweeps along path.  verify: grid.swept
Swept(m, path) == UNION {Shadow(m, c) : c \in PathCells(path)}

Sign(k) == IF k > 0 THEN 1 ELSE IF k < 0 THEN -1 ELSE 0

\* The cells of the rectilinear segment a -> b, from a to b.
SegmentSeq(a, b) ==
    [k \in 1 .. Abs(b[1] - a[1]) + Abs(b[2] - a[2]) + 1 |->
        <<a[1] + Sign(b[1] - a[1]) * (k - 1), a[2] + Sign(b[2] - a[2]) * (k - 1)>>]

\* The cells a module passes along path, in order (a path of unit steps
\* sweeping what path sweeps).  verify: grid.cell_seq
RECURSIVE CellSeq(_)
CellSeq(path) ==
    IF Len(path) = 1 THEN path
    ELSE SegmentSeq(path[1], path[2]) \o Tail(CellSeq(Tail(path)))

\* Candidate paths, in the planner's fixed order (paper §5, docs/design.md §3).
\* verify: grid.straight_candidates
StraightCandidates(src, dest) ==
    IF src = dest THEN << <<src>> >>
    ELSE IF src[1] = dest[1] \/ src[2] = dest[2] THEN << <<src, dest>> >>
    ELSE << >>

\* x first, then y first.  verify: grid.l_candidates
LCandidates(src, dest) ==
    IF src[1] # dest[1] /\ src[2] # dest[2]
    THEN << <<src, <<dest[1], src[2]>>, dest>>, <<src, <<src[1], dest[2]>>, dest>> >>
    ELSE << >>

\* Retract along the own cable to depth r, across, extend; r from just
\* below the shallower end down to the cable edge (least retraction first).
\* verify: grid.retract_candidates
RetractCandidates(m, src, dest) ==
    LET a1 == Across(m, src)
        a2 == Across(m, dest)
        k == IF Depth(m, src) < Depth(m, dest) THEN Depth(m, src) ELSE Depth(m, dest)
    IN IF a1 = a2 THEN << >>
       ELSE [i \in 1 .. k |-> <<src, FrameCell(m, a1, k - i), FrameCell(m, a2, k - i), dest>>]

\* verify: grid.candidates
Candidates(m, src, dest, straight) ==
    IF straight THEN StraightCandidates(src, dest)
    ELSE StraightCandidates(src, dest) \o LCandidates(src, dest)
           \o RetractCandidates(m, src, dest)

\* The first candidate whose swept cells avoid blocked, or << >> when none.
\* blocked: the cells the other modules occupy in the chosen perspective.
\* verify: grid.plan_path
PlanPath(m, src, dest, blocked, straight) ==
    LET cand == Candidates(m, src, dest, straight)
        free == {i \in DOMAIN cand : Swept(m, cand[i]) \cap blocked = {}}
    IN IF free = {} THEN << >> ELSE cand[Min(free)]

\* The path that sweeps the least: retract to the cable edge (depth 0),
\* across, extend; straight when both ends share the across coordinate.
\* Every path from src to dest sweeps both end shadows and, at every
\* across coordinate between, the depth-0 cell; this one sweeps exactly
\* that, so it avoids whatever any path avoids and hits a subset of what
\* any path hits.  verify: grid.lowest_path
LowestPath(m, src, dest) ==
    LET a1 == Across(m, src)
        a2 == Across(m, dest)
        down == IF Depth(m, src) = 0 THEN << >> ELSE <<FrameCell(m, a1, 0)>>
        up == IF Depth(m, dest) = 0 THEN << >> ELSE <<FrameCell(m, a2, 0)>>
    IN IF src = dest THEN <<src>>
       ELSE IF a1 = a2 THEN <<src, dest>>
       ELSE <<src>> \o down \o up \o <<dest>>

\* The displacement search's path for module m when none avoids everybody
\* (§3.3.1 step 3): the lowest one (the straight one if asked for), if it
\* avoids the blocked cells of the modules that may not be displaced;
\* << >> otherwise.  verify: grid.route
Route(m, src, dest, fixedBlocked, straight) ==
    LET cand == IF straight THEN StraightCandidates(src, dest) ELSE <<LowestPath(m, src, dest)>>
    IN IF cand # << >> /\ Swept(m, cand[1]) \cap fixedBlocked = {} THEN cand[1] ELSE << >>

\* Ranking of displacement destinations: nearest (Manhattan) first, then
\* smaller x, then smaller y.  verify: grid.displacement_key
DisplacementKey(from, c) ==
    (Abs(c[1] - from[1]) + Abs(c[2] - from[2])) * 10000 + c[1] * 100 + c[2]

\* The rule before issue 15 (kept for DebugOldSearchInv, the witness that
\* the rule above serves requests this one cannot): the best-ranked cell
\* clear of everybody that o reaches around the fixed modules by PlanPath;
\* failing that, the best-ranked clear of the fixed ones only.
OldDisplacementDestination(o, from, at, fixed, reserved) ==
    LET fixedBlocked == UNION {Shadow(n, at[n]) : n \in fixed \ {o}}
        Ok(among) == {c \in Cell : /\ Shadow(o, c) \cap (reserved \cup UNION {Shadow(n, at[n]) : n \in among \ {o}}) = {}
                                   /\ PlanPath(o, from, c, fixedBlocked, FALSE) # << >>}
        Best(S) == CHOOSE c \in S : \A c2 \in S : DisplacementKey(from, c) <= DisplacementKey(from, c2)
    IN IF Ok(Module) # {} THEN Best(Ok(Module))
       ELSE IF Ok(fixed) # {} THEN Best(Ok(fixed))
       ELSE NoCell

\* Where to displace module o: of the cells whose shadow avoids the
\* reserved cells and the fixed modules (those that cannot be displaced in
\* turn) and that o can reach around the fixed modules, the one whose way
\* there (its Route) displaces the fewest of the others as placed in at,
\* then the best-ranked; so the best-ranked cell clear of everybody that o
\* reaches displacing nobody, if there is one; NoCell if none.
\* verify: grid.displacement_destination
DisplacementDestination(o, from, at, fixed, reserved) ==
    LET fixedBlocked == UNION {Shadow(n, at[n]) : n \in fixed \ {o}}
        Way(c) == Route(o, from, c, fixedBlocked, FALSE)
        Ok == {c \in Cell : Shadow(o, c) \cap (reserved \cup fixedBlocked) = {} /\ Way(c) # << >>}
        Disturbed(c) == {n \in Module \ (fixed \cup {o}) : Shadow(n, at[n]) \cap Swept(o, Way(c)) # {}}
        Rank(c) == Cardinality(Disturbed(c)) * 100000000 + DisplacementKey(from, c)
    IN IF Ok = {} THEN NoCell
       ELSE CHOOSE c \in Ok : \A c2 \in Ok : Rank(c) <= Rank(c2)

\* The elements of S in increasing order of key[x] (keys distinct).
RECURSIVE SortedBy(_, _)
SortedBy(S, key) ==
    IF S = {} THEN << >>
    ELSE LET x == CHOOSE x \in S : \A y \in S : key[x] <= key[y]
         IN <<x>> \o SortedBy(S \ {x}, key)

-----------------------------------------------------------------------------
VARIABLES
    modulePos,    \* modulePos[m]: m's cell; while m moves, its origin (it jumps to the destination on completion)
    moduleOwner,  \* moduleOwner[m]: the process owning m, or NoProcess (§3.1 ownership request/release)
    movePath,     \* movePath[m]: via points of m's planned (committed or moving) move, from modulePos[m]; << >> when none
    moveStarted,  \* moveStarted[m]: TRUE while m's planned move is in progress (m is MOVING)
    movePrec,     \* movePrec[m]: precedence of m's planned move (§3.3.2); 0 when none
    moveRequest,  \* moveRequest[m]: id of the request m's planned move serves (its own, or the one it is displaced for); NoRequest
    moveProgress, \* moveProgress[m]: how many cells of CellSeq(movePath[m]) m has passed (Stepping); 0 unless moving
    ownerQueue,   \* ownerQueue[m]: ids of the owner's queued requests for m (§3.2)
    othersQueue,  \* othersQueue[m]: ids of the other processes' queued requests for m (§3.2)
    queueOrder,   \* queueOrder[m]: with Ageing, the queued requests for m in the order sent (<< >> without: it matters to ageing only)
    requestState, \* requestState[i]: "new" (not sent), "illegal" / "arrived" (sent, illegal resp. immediate, awaiting the daemon, never queued), "queued", "committed", "done", "rejected", "cancelled" (withdrawn by its process, or because it left)
    precIndex,    \* the global precedence index (§3.3.2): precedence of the last committed request; back to 0 when nothing is planned
    notified,     \* ids of the requests whose process has been notified of completion (§3.1 notify)
    requestAge,   \* requestAge[i]: times i was passed over as its module's oldest available request (always 0 unless Ageing)
    ownershipOrder, \* ownershipOrder[m]: the queued and committed acquire and release requests for m, in the order they were sent
    processLeft   \* the processes that have left (their session ended, or they died)

\* Variable groups, so that an action's UNCHANGED names what it leaves alone.
moduleVars  == <<modulePos, moduleOwner>>                      \* where the modules rest, who owns them
moveVars    == <<movePath, moveStarted, movePrec, moveRequest, moveProgress>>  \* the planned moves
queueVars   == <<ownerQueue, othersQueue, queueOrder>>         \* the modules' queues
vars == <<moduleVars, moveVars, queueVars, requestState, precIndex, notified, requestAge, ownershipOrder,
          processLeft>>

-----------------------------------------------------------------------------
(***************************************************************************)
(* Module states and perspectives (§3.2).                                  *)
(***************************************************************************)
Planned(m)   == movePath[m] # << >>
Moving(m)    == moveStarted[m]
Committed(m) == Planned(m) /\ ~moveStarted[m]
Dest(m)      == movePath[m][Len(movePath[m])]
\* What is left of m's planned move: the whole path until it has passed a
\* cell of it.  model: kinematics.remaining_path
RestPath(m)  == IF moveProgress[m] = 0 THEN movePath[m]
                ELSE SubSeq(CellSeq(movePath[m]), moveProgress[m] + 1, Len(CellSeq(movePath[m])))

\* The queue the daemon services: the owner's while m is owned (§3.2).
ServicedQueue(m) == IF moduleOwner[m] = NoProcess THEN othersQueue[m] ELSE ownerQueue[m]

\* model: scheduler.module_state
ModuleState(m) ==
    IF Moving(m) THEN "MOVING"
    ELSE IF Committed(m) THEN "COMMITTED"
    ELSE IF ServicedQueue(m) # {} THEN "WAITING"
    ELSE "IDLE"

\* The cells obstacle module n occupies in each perspective.
\* STATIC: moving and committed modules at their destinations.
StaticPos(n) == IF Planned(n) THEN Dest(n) ELSE modulePos[n]
StaticArea(n) == Shadow(n, StaticPos(n))
\* COMMITTED: committed modules sweep their whole path, moving ones the rest of it.
CommittedArea(n) == IF Planned(n) THEN Swept(n, RestPath(n)) ELSE Shadow(n, modulePos[n])
\* IN_PROGRESS for a move of precedence prec: moving modules (the rest of
\* their path) and committed ones of higher precedence sweep their path;
\* the rest are where they are.
InProgressArea(n, prec) ==
    IF Moving(n) \/ (Committed(n) /\ movePrec[n] > prec)
    THEN Swept(n, RestPath(n)) ELSE Shadow(n, modulePos[n])

\* model: scheduler.placements (perspective STATIC / COMMITTED / IN_PROGRESS)
StaticBlocked(m)    == UNION {StaticArea(n) : n \in Module \ {m}}
CommittedBlocked(m) == UNION {CommittedArea(n) : n \in Module \ {m}}
InProgressBlocked(m, prec) == UNION {InProgressArea(n, prec) : n \in Module \ {m}}

-----------------------------------------------------------------------------
(***************************************************************************)
(* The displacement search of §3.3.1 step 3: depth first, no backtracking. *)
(*                                                                         *)
(* The search state s records: ok; moves, the post-order sequence of       *)
(* <<module, path>>; at, where each module is represented (the STATIC      *)
(* perspective, visited modules at their new destinations once their node  *)
(* is done); visited, the modules in the tree; reserved, the cells swept by *)
(* the paths of the tree so far, which no displacement destination may    *)
(* touch.  A node's path avoids everybody if it can; otherwise it is the  *)
(* lowest path (Route), if that avoids the modules that are not free       *)
(* (free: displaceable, no planned move, not owned by another process;    *)
(* not yet in the tree), and the free modules it hits are its children,   *)
(* displaced to destinations chosen by DisplacementDestination (least     *)
(* disturbance, then nearest), farthest displacement first (ties:         *)
(* module order), so that a module that must travel past a neighbour takes *)
(* the neighbour along as its own child; with several children, one with  *)
(* no place fails the node at once.                                        *)
(***************************************************************************)
Displaceable(n, p) == ~Planned(n) /\ moduleOwner[n] \in {NoProcess, p}

InitSearch == [ok |-> TRUE, moves |-> << >>, at |-> [n \in Module |-> StaticPos(n)],
               visited |-> {}, reserved |-> {}, old |-> FALSE]

RECURSIVE Visit(_, _, _, _, _), VisitAll(_, _, _)

\* The modules that may not be displaced for process p in search state s.
Fixed(p, s) == {n \in Module : ~(n \notin s.visited /\ Displaceable(n, p))}

\* Where o would be displaced to now.  model: search._Cascade.destination
Destination(o, p, s) ==
    IF s.old THEN OldDisplacementDestination(o, modulePos[o], s.at, Fixed(p, s), s.reserved)
    ELSE DisplacementDestination(o, modulePos[o], s.at, Fixed(p, s), s.reserved)

\* Children's order: farthest displacement (Manhattan) first, then module
\* order.  model: search._Cascade.child_key
ChildKey(o, p, s) ==
    LET dd == Destination(o, p, s)
    IN -(Abs(dd[1] - modulePos[o][1]) + Abs(dd[2] - modulePos[o][2])) * 1000 + o

\* Node: module k must reach d for process p.  model: search._Cascade.visit
Visit(k, d, p, straight, s) ==
    LET s1 == [s EXCEPT !.visited = @ \cup {k}]
        Free(n) == n \notin s1.visited /\ Displaceable(n, p)
        fixed == {n \in Module \ {k} : ~Free(n)}
        \* A path around everybody first (no displacement needed); else one
        \* around the modules that may not be displaced.
        direct == PlanPath(k, modulePos[k], d, UNION {Shadow(n, s1.at[n]) : n \in Module \ {k}}, straight)
        around == UNION {Shadow(n, s1.at[n]) : n \in fixed}
        path == IF direct # << >> THEN direct
                ELSE IF s1.old THEN PlanPath(k, modulePos[k], d, around, straight)   \* the rule before issue 15
                ELSE Route(k, modulePos[k], d, around, straight)
        sw == Swept(k, path)
        obstructing == {n \in Module \ {k} : Free(n) /\ Shadow(n, s1.at[n]) \cap sw # {}}
        s1r == [s1 EXCEPT !.reserved = @ \cup sw]
        \* With several children, each needs a place to be ordered; one with
        \* none fails the node at once.
        several == Cardinality(obstructing) > 1
        placeless == several /\ \E n \in obstructing : Destination(n, p, s1r) = NoCell
        order == IF ~several THEN SortedBy(obstructing, [n \in obstructing |-> n])
                 ELSE SortedBy(obstructing, [n \in obstructing |-> ChildKey(n, p, s1r)])
        s2 == IF placeless THEN [s1r EXCEPT !.ok = FALSE] ELSE VisitAll(order, p, s1r)
        \* Its children at their new places, k moves by the planner's first
        \* path in that world if there is one (kept clear by the places chosen
        \* after it, as the lowest path is); the lowest path only cleared the way.
        again == PlanPath(k, modulePos[k], d, UNION {Shadow(n, s2.at[n]) : n \in Module \ {k}}, straight)
        chosen == IF s1.old \/ again = << >> THEN path ELSE again
    IN IF path = << >> THEN [s1 EXCEPT !.ok = FALSE]
       ELSE IF ~s2.ok THEN s2
       ELSE [s2 EXCEPT !.moves = Append(@, <<k, chosen>>), !.at[k] = d, !.reserved = @ \cup Swept(k, chosen)]

\* Children, one after the other; the first failure fails the search.
\* model: the loop over the children in commitment._Cascade.visit
VisitAll(seq, p, s) ==
    IF seq = << >> \/ ~s.ok THEN s
    ELSE LET o == Head(seq)
             dd == Destination(o, p, s)
         IN IF o \in s.visited THEN VisitAll(Tail(seq), p, s)
            ELSE IF dd = NoCell THEN [s EXCEPT !.ok = FALSE]
            ELSE VisitAll(Tail(seq), p, Visit(o, dd, p, FALSE, s))

-----------------------------------------------------------------------------
(***************************************************************************)
(* Requests (§3.1, §3.2).                                                  *)
(***************************************************************************)
Straight(r) == "straight_line" \in r.attrs

PendingAcquire(p, m) ==
    \E q \in Request : /\ q.process = p /\ q.module = m /\ "acquire" \in q.attrs
                       /\ requestState[q.id] \in {"queued", "committed"}

\* Illegal requests are discarded, never queued (§3.2, docs/design.md §5).
\* model: scheduler.illegal
Illegal(r) ==
    \/ r.dest \notin Cell
    \/ {"acquire", "release"} \subseteq r.attrs
    \/ /\ "release" \in r.attrs
       /\ moduleOwner[r.module] # r.process
       /\ ~PendingAcquire(r.process, r.module)

\* A process's acquire and release requests for one module take effect in
\* the order it sent them (§3.2 serves requests on availability, but served
\* before the acquire it follows, a release would change nothing and the
\* acquire would then leave the module owned for good). EarlierOwnership(r):
\* the ownership requests of r's process for r's module sent before r and
\* not yet done (for an immediate r, which is never in the order: all).
\* model: scheduler.earlier_ownership
Ownership(r) == {"acquire", "release"} \cap r.attrs # {}
EarlierOwnership(r) ==
    LET s == ownershipOrder[r.module]
        at == IF \E j \in DOMAIN s : s[j] = r.id THEN CHOOSE j \in DOMAIN s : s[j] = r.id ELSE Len(s) + 1
    IN {s[j] : j \in {j \in 1..(at - 1) : ReqOf(s[j]).process = r.process}}

\* The daemon may consider r now: its module has no planned move and r is
\* in the queue being serviced, or r is an immediate request just arrived
\* for a module its process may move.
\* A process's acquire and release requests for a module take effect in the
\* order sent.  A rule a *Bug configuration may override to show that
\* a check catches its absence (MCOwnBug.cfg: InOrder <- AnyOrder).
InOrder(r) == Ownership(r) => EarlierOwnership(r) = {}

Eligible(r) ==
    /\ ~Planned(r.module)
    /\ InOrder(r)
    /\ \/ requestState[r.id] = "queued" /\ r.id \in ServicedQueue(r.module)
       \/ requestState[r.id] = "arrived" /\ moduleOwner[r.module] \in {NoProcess, r.process}

\* §3.3.1 step 1: a path in the COMMITTED perspective.
Step1Path(r) == PlanPath(r.module, modulePos[r.module], r.dest, CommittedBlocked(r.module), Straight(r))
\* §3.3.1 step 2: a path in the STATIC perspective.
Step2Path(r) == PlanPath(r.module, modulePos[r.module], r.dest, StaticBlocked(r.module), Straight(r))
\* §3.3.1 step 3: the displacement search (not for non_disturbing requests).
\* model: search.find_commitment
Cascade(r) == Visit(r.module, r.dest, r.process, Straight(r), InitSearch)
\* The search before issue 15 (its path the planner's first around the fixed
\* modules, its places OldDisplacementDestination's), for DebugOldSearchInv.
OldCascade(r) == Visit(r.module, r.dest, r.process, Straight(r), [InitSearch EXCEPT !.old = TRUE])
MayDisplace(r) == "non_disturbing" \notin r.attrs

\* r can be committed now under the pure availability rule (§3.2).
Available(r) ==
    /\ Eligible(r)
    /\ \/ Step1Path(r) # << >>
       \/ /\ requestState[r.id] = "queued"
          /\ \/ Step2Path(r) # << >>
             \/ MayDisplace(r) /\ Cascade(r).ok

\* Ageing (option): the oldest queued request for module m that is
\* available now (the first in queueOrder; NoRequest if none).
OldestAvailable(m) ==
    LET k == {j \in DOMAIN queueOrder[m] : Available(ReqOf(queueOrder[m][j]))}
    IN IF k = {} THEN NoRequest ELSE queueOrder[m][Min(k)]

\* Once the oldest available request has been passed over Patience times,
\* it goes first (Patience 0: service in order among the available).
\* model: scheduler.aged_first
AgedFirst(r) ==
    LET o == OldestAvailable(r.module)
    IN o # r.id => requestAge[o] < Patience

-----------------------------------------------------------------------------
(***************************************************************************)
(* Environment.                                                            *)
(***************************************************************************)

\* A process sends request r (§3.1); a legal non-immediate request joins
\* the owner queue if its process owns the module, else the others queue
\* (§3.2); illegal and immediate ones await the daemon's verdict unqueued.
\* model: scheduler.submit_request
SubmitRequest(r) ==
    /\ r.process \notin processLeft
    /\ \/ requestState[r.id] = "new"
       \/ Reissue /\ requestState[r.id] \in {"done", "rejected", "cancelled"}
    /\ LET m == r.module IN
       CASE Illegal(r) ->
              /\ requestState' = [requestState EXCEPT ![r.id] = "illegal"]
              /\ UNCHANGED queueVars
         [] "immediate" \in r.attrs ->
              /\ requestState' = [requestState EXCEPT ![r.id] = "arrived"]
              /\ UNCHANGED queueVars
         [] moduleOwner[m] = r.process ->
              /\ requestState' = [requestState EXCEPT ![r.id] = "queued"]
              /\ ownerQueue' = [ownerQueue EXCEPT ![m] = @ \cup {r.id}]
              /\ queueOrder' = [queueOrder EXCEPT ![m] = IF Ageing THEN Append(@, r.id) ELSE @]
              /\ UNCHANGED othersQueue
         [] OTHER ->
              /\ requestState' = [requestState EXCEPT ![r.id] = "queued"]
              /\ othersQueue' = [othersQueue EXCEPT ![m] = @ \cup {r.id}]
              /\ queueOrder' = [queueOrder EXCEPT ![m] = IF Ageing THEN Append(@, r.id) ELSE @]
              /\ UNCHANGED ownerQueue
    /\ ownershipOrder' = IF Ownership(r) /\ ~Illegal(r) /\ "immediate" \notin r.attrs
                         THEN [ownershipOrder EXCEPT ![r.module] = Append(@, r.id)]
                         ELSE ownershipOrder
    /\ notified' = notified \ {r.id}
    /\ requestAge' = [requestAge EXCEPT ![r.id] = 0]   \* sent again, it waits afresh
    /\ UNCHANGED <<moduleVars, moveVars, precIndex, processLeft>>

\* With Stepping, a motion in progress passes the next cell of its path:
\* what it has left behind is free again (the model's moving module, at a
\* later instant of its motion).  model: kinematics.remaining_path in time
AdvanceMove(m) ==
    /\ Stepping
    /\ Moving(m)
    /\ moveProgress[m] < Len(CellSeq(movePath[m])) - 1
    /\ moveProgress' = [moveProgress EXCEPT ![m] = @ + 1]
    /\ UNCHANGED <<moduleVars, movePath, moveStarted, movePrec, moveRequest, queueVars, requestState, precIndex,
                   notified, requestAge, ownershipOrder, processLeft>>

\* A motion finishes (§3.3): module m arrives at its destination.  If the
\* move was m's own request, that request is done: its process acquires or
\* releases m as asked (on release the owner queue joins the others queue,
\* on acquisition the new owner's waiting requests join the owner queue,
\* §3.2) and is notified if it asked to be (§3.1).
\* model: scheduler.complete_move
CompleteMove(m) ==
    /\ Moving(m)
    /\ Stepping => moveProgress[m] = Len(CellSeq(movePath[m])) - 1
    /\ LET i == moveRequest[m]
           r == ReqOf(i)
           own == r.module = m
           owner2 == IF own /\ "acquire" \in r.attrs /\ r.process \notin processLeft THEN r.process
                     ELSE IF own /\ "release" \in r.attrs /\ moduleOwner[m] = r.process
                     THEN NoProcess
                     ELSE moduleOwner[m]
           released == owner2 = NoProcess /\ moduleOwner[m] # NoProcess
           acquired == owner2 # NoProcess /\ owner2 # moduleOwner[m]
           mine == {q \in othersQueue[m] : ReqOf(q).process = owner2}
       IN /\ modulePos' = [modulePos EXCEPT ![m] = Dest(m)]
          /\ moduleOwner' = [moduleOwner EXCEPT ![m] = owner2]
          /\ ownerQueue' = IF released THEN [ownerQueue EXCEPT ![m] = {}]
                           ELSE IF acquired THEN [ownerQueue EXCEPT ![m] = @ \cup mine]
                           ELSE ownerQueue
          /\ othersQueue' = IF released THEN [othersQueue EXCEPT ![m] = @ \cup ownerQueue[m]]
                            ELSE IF acquired THEN [othersQueue EXCEPT ![m] = @ \ mine]
                            ELSE othersQueue
          /\ UNCHANGED queueOrder
          /\ requestState' = IF own THEN [requestState EXCEPT ![i] = "done"] ELSE requestState
          /\ notified' = IF own /\ "notify" \in r.attrs THEN notified \cup {i} ELSE notified
          /\ ownershipOrder' = IF own THEN [ownershipOrder EXCEPT ![m] = SelectSeq(@, LAMBDA x : x # i)]
                               ELSE ownershipOrder
    /\ movePath' = [movePath EXCEPT ![m] = << >>]
    /\ moveStarted' = [moveStarted EXCEPT ![m] = FALSE]
    /\ movePrec' = [movePrec EXCEPT ![m] = 0]
    /\ moveRequest' = [moveRequest EXCEPT ![m] = NoRequest]
    /\ moveProgress' = [moveProgress EXCEPT ![m] = 0]
    \* Precedences are compared only among planned moves: with none left the
    \* index may start afresh (this keeps Reissue models finite).
    /\ precIndex' = IF \A n \in Module \ {m} : ~Planned(n) THEN 0 ELSE precIndex
    /\ UNCHANGED <<requestAge, processLeft>>

\* A process leaves (its session ends, or it dies; docs/design.md §8): what it
\* owns is released, its requests not yet committed are withdrawn
\* (cancelled), and it sends no more. Its planned moves still finish, so
\* the planning state stays consistent, but an acquire among them no
\* longer takes effect.
\* model: scheduler.leave_process
LeaveProcess(p) ==
    /\ Leaving /\ p \notin processLeft
    /\ LET gone == {i \in RequestId : ReqOf(i).process = p /\ requestState[i] \in {"illegal", "arrived", "queued"}}
       IN /\ processLeft' = processLeft \cup {p}
          /\ requestState' = [i \in RequestId |-> IF i \in gone THEN "cancelled" ELSE requestState[i]]
          /\ moduleOwner' = [m \in Module |-> IF moduleOwner[m] = p THEN NoProcess ELSE moduleOwner[m]]
          /\ ownerQueue' = [m \in Module |-> IF moduleOwner[m] = p THEN {} ELSE ownerQueue[m] \ gone]
          /\ othersQueue' = [m \in Module |-> (othersQueue[m] \cup (IF moduleOwner[m] = p THEN ownerQueue[m] ELSE {})) \ gone]
          /\ ownershipOrder' = [m \in Module |-> SelectSeq(ownershipOrder[m], LAMBDA i : i \notin gone)]
          /\ queueOrder' = [m \in Module |-> SelectSeq(queueOrder[m], LAMBDA i : i \notin gone)]
    /\ UNCHANGED <<modulePos, moveVars, precIndex, notified, requestAge>>

\* A process withdraws one of its requests that is not yet committed: it
\* leaves its queue (or the daemon's inbox) and the ownership order.  A
\* committed request cannot be withdrawn: its moves are part of the
\* consistent planning state that lets every committed move finish (§3.3).
\* Only its own process withdraws a request (the parameter names both).
\* model: scheduler.cancel_request
CancelRequest(r) ==
    /\ Cancelling /\ r.process \notin processLeft
    /\ requestState[r.id] \in {"illegal", "arrived", "queued"}
    /\ requestState' = [requestState EXCEPT ![r.id] = "cancelled"]
    /\ ownerQueue' = [ownerQueue EXCEPT ![r.module] = @ \ {r.id}]
    /\ othersQueue' = [othersQueue EXCEPT ![r.module] = @ \ {r.id}]
    /\ ownershipOrder' = [ownershipOrder EXCEPT ![r.module] = SelectSeq(@, LAMBDA x : x # r.id)]
    /\ queueOrder' = [queueOrder EXCEPT ![r.module] = SelectSeq(@, LAMBDA x : x # r.id)]
    /\ UNCHANGED <<moduleVars, moveVars, precIndex, notified, requestAge, processLeft>>

-----------------------------------------------------------------------------
(***************************************************************************)
(* Scheduler (the daemon).                                                 *)
(***************************************************************************)

\* The daemon discards a request that arrived illegal, or an immediate one
\* that cannot start now (§3.1 Immediate, §3.2); it is never queued.
\* model: scheduler.reject_request
RejectRequest(r) ==
    /\ \/ requestState[r.id] = "illegal"
       \/ requestState[r.id] = "arrived" /\ ~(Eligible(r) /\ Step1Path(r) # << >>)
    /\ requestState' = [requestState EXCEPT ![r.id] = "rejected"]
    /\ UNCHANGED <<moduleVars, moveVars, queueVars, precIndex, notified, requestAge, ownershipOrder, processLeft>>

\* The daemon turns request r into committed moves (§3.3.1), trying in turn:
\* step 1, a path in the COMMITTED perspective: commit it and start it now;
\* step 2, a path in the STATIC perspective: commit it;
\* step 3 (not non_disturbing), the displacement search: commit all the
\* moves of the tree.  All get the next precedence (the index decrements,
\* §3.3.2).  Immediate requests only take step 1.
\* model: scheduler.commit_move
CommitMove(r) ==
    /\ Eligible(r)
    /\ requestState' = [requestState EXCEPT ![r.id] = "committed"]
    /\ Available(r)
    /\ (Ageing /\ requestState[r.id] = "queued") => AgedFirst(r)
    /\ LET m == r.module
           prec == precIndex - 1
           p1 == Step1Path(r)
           p2 == Step2Path(r)
           moves == IF p1 # << >> THEN << <<m, p1>> >>
                    ELSE IF p2 # << >> THEN << <<m, p2>> >>
                    ELSE Cascade(r).moves
           M == {moves[j][1] : j \in DOMAIN moves}
           PathOf(k) == moves[CHOOSE j \in DOMAIN moves : moves[j][1] = k][2]
       IN /\ movePath' = [k \in Module |-> IF k \in M THEN PathOf(k) ELSE movePath[k]]
          /\ moveStarted' = [moveStarted EXCEPT ![m] = (p1 # << >>)]
          /\ movePrec' = [k \in Module |-> IF k \in M THEN prec ELSE movePrec[k]]
          /\ moveRequest' = [k \in Module |-> IF k \in M THEN r.id ELSE moveRequest[k]]
          /\ precIndex' = prec
          /\ ownerQueue' = [ownerQueue EXCEPT ![m] = @ \ {r.id}]
          /\ othersQueue' = [othersQueue EXCEPT ![m] = @ \ {r.id}]
          /\ queueOrder' = [queueOrder EXCEPT ![m] = SelectSeq(@, LAMBDA x : x # r.id)]
          \* model: scheduler.passed_over (the policy's Action.passes)
          /\ requestAge' =
               IF Ageing /\ requestState[r.id] = "queued" /\ OldestAvailable(m) # r.id
               THEN [requestAge EXCEPT ![OldestAvailable(m)] = @ + 1]
               ELSE requestAge
    /\ UNCHANGED <<moduleVars, moveProgress, notified, ownershipOrder, processLeft>>

\* The daemon starts m's committed move when its path is free in the
\* IN_PROGRESS perspective of its precedence (§3.3.2).
\* model: scheduler.start_move
\* The IN_PROGRESS check (§3.3.2); overridden in MC2Bug.cfg (StartCheck <- NoCheck).
StartCheck(m) == Swept(m, movePath[m]) \cap InProgressBlocked(m, movePrec[m]) = {}

StartMove(m) ==
    /\ Committed(m)
    /\ StartCheck(m)
    /\ moveStarted' = [moveStarted EXCEPT ![m] = TRUE]
    /\ UNCHANGED <<moduleVars, movePath, movePrec, moveRequest, moveProgress, queueVars, requestState, precIndex, notified,
                   requestAge, ownershipOrder, processLeft>>

-----------------------------------------------------------------------------
Init ==
    /\ modulePos = InitPos
    /\ moduleOwner = InitOwner
    /\ movePath = [m \in Module |-> << >>]
    /\ moveStarted = [m \in Module |-> FALSE]
    /\ movePrec = [m \in Module |-> 0]
    /\ moveRequest = [m \in Module |-> NoRequest]
    /\ moveProgress = [m \in Module |-> 0]
    /\ ownerQueue = [m \in Module |-> {}]
    /\ othersQueue = [m \in Module |-> {}]
    /\ queueOrder = [m \in Module |-> << >>]
    /\ requestState = [i \in RequestId |-> "new"]
    /\ precIndex = 0
    /\ notified = {}
    /\ requestAge = [i \in RequestId |-> 0]
    /\ ownershipOrder = [m \in Module |-> << >>]
    /\ processLeft = {}

Scheduler ==
    \/ \E r \in Request : RejectRequest(r)
    \/ \E r \in Request : CommitMove(r)
    \/ \E m \in Module : StartMove(m)

Environment ==
    \/ \E r \in Request : SubmitRequest(r)
    \/ \E m \in Module : AdvanceMove(m)
    \/ \E m \in Module : CompleteMove(m)
    \/ \E p \in Process : LeaveProcess(p)
    \/ \E r \in Request : CancelRequest(r)

Next == Scheduler \/ Environment

\* The daemon's control cycle looks at every module (§3.3): weak fairness
\* per module for commitment, and on starting and rejecting.
CommitFor(m) == \E r \in Request : r.module = m /\ CommitMove(r)

\* ENABLED <<CommitFor(m)>>_vars computed by hand (CommitMove always
\* changes requestState), so that WF_vars(CommitFor(m)) can be written out
\* as <>[]CanCommit(m) => []<><<CommitFor(m)>>_vars: TLC 2.15 evaluates
\* ENABLED of this action five times slower than the predicate.
CanCommit(m) ==
    \E r \in Request :
        /\ r.module = m /\ Available(r)
        /\ (Ageing /\ requestState[r.id] = "queued") => AgedFirst(r)

\* CanCommit is TLC's ENABLED, checked once on the *Enabled configurations
\* (MCPrec, MCOwnDisplace, and MCFair for the ageing part). TLC's ENABLED
\* of a commit that needs the displacement search is too slow to check on
\* the worlds with cascades (MC2, MCEdge: minutes a state).
EnabledInv == \A m \in Module : CanCommit(m) <=> ENABLED <<CommitFor(m)>>_vars

Fairness ==
    /\ \A m \in Module : <>[]CanCommit(m) => []<><<CommitFor(m)>>_vars
    /\ \A m \in Module : WF_vars(StartMove(m))
    /\ WF_vars(\E r \in Request : RejectRequest(r))

Spec == Init /\ [][Next]_vars /\ Fairness

\* Quiescence, stated rather than allowed by -deadlock: once nothing can
\* happen any more, every request has been sent (unless its process left),
\* nothing is planned, nothing awaits a verdict, and each request still
\* queued waits for ever for one of the reasons WhyStuck names. The *Quiet
\* configurations check SpecQuiet (Next, and Quiesce where Settled holds)
\* without -deadlock: a dead end that is not Settled fails as a deadlock.
\* model: engine.quiesce (its Quiesce event lists the waiting requests)
WhyStuck(r) ==
    CASE Ownership(r) /\ EarlierOwnership(r) # {}
            -> "an earlier acquire or release of its process is not served"
      [] r.id \notin ServicedQueue(r.module)
            -> "its module is owned by another process"
      [] Step2Path(r) # << >>
            -> "none"
      [] Straight(r)
            -> "no straight path"
      [] ~MayDisplace(r)
            -> "non_disturbing, and no path without displacing"
      [] Cascade(r).ok
            -> "none"
      [] OTHER
            -> "no path, and no displacement cascade"

Settled ==
    /\ \A m \in Module : ~Planned(m)
    /\ \A r \in Request :
         \/ requestState[r.id] \in {"done", "rejected", "cancelled"}
         \/ requestState[r.id] = "new" /\ r.process \in processLeft
         \/ requestState[r.id] = "queued" /\ WhyStuck(r) # "none"

Quiesce == Settled /\ UNCHANGED vars
SpecQuiet == Init /\ [][Next \/ Quiesce]_vars

\* Meant to fail: a request can wait for ever in a Settled state (MC3Stuck).
DebugStuckInv == ~(Settled /\ \E r \in Request : requestState[r.id] = "queued")

-----------------------------------------------------------------------------
(***************************************************************************)
(* Invariants.                                                             *)
(***************************************************************************)
Path == Seq(Cell)

TypeOK ==
    /\ modulePos \in [Module -> Cell]
    /\ moduleOwner \in [Module -> Process \cup {NoProcess}]
    /\ movePath \in [Module -> Path]
    /\ moveStarted \in [Module -> BOOLEAN]
    /\ movePrec \in [Module -> Int]
    /\ moveRequest \in [Module -> RequestId \cup {NoRequest}]
    /\ moveProgress \in [Module -> Nat]
    /\ \A m \in Module : moveProgress[m] > 0 => Moving(m) /\ moveProgress[m] < Len(CellSeq(movePath[m]))
    /\ ownerQueue \in [Module -> SUBSET RequestId]
    /\ othersQueue \in [Module -> SUBSET RequestId]
    /\ queueOrder \in [Module -> Seq(RequestId)]
    /\ requestState \in [RequestId -> {"new", "illegal", "arrived", "queued",
                                       "committed", "done", "rejected", "cancelled"}]
    /\ precIndex \in Int /\ precIndex <= 0
    /\ notified \subseteq RequestId
    /\ requestAge \in [RequestId -> Nat]
    /\ ownershipOrder \in [Module -> Seq(RequestId)]
    /\ processLeft \subseteq Process
    /\ \A m \in Module : ModuleState(m) \in {"MOVING", "COMMITTED", "WAITING", "IDLE"}
TypeOKInv == TypeOK

\* The cells m occupies right now.
Occupied(m) == IF Moving(m) THEN Swept(m, RestPath(m)) ELSE Shadow(m, modulePos[m])

\* No two shadows overlap, moving modules counted by their swept cells.
NoOverlapInv ==
    \A m, n \in Module : m < n => Occupied(m) \cap Occupied(n) = {}

\* Where n will be once the moves in progress end.
AfterArea(n) == IF Moving(n) THEN Shadow(n, Dest(n)) ELSE Shadow(n, modulePos[n])
\* A committed move is viable: collision-free once the moves in progress end.
Viable(m) == Swept(m, movePath[m]) \cap UNION {AfterArea(n) : n \in Module \ {m}} = {}

\* Consistent planning state (§3.3): the planned moves are compatible.
ConsistentInv ==
    /\ NoOverlapInv
    /\ (\E m \in Module : Committed(m)) => \E m \in Module : Committed(m) /\ Viable(m)
    /\ \A m \in Module : Planned(m) => movePath[m][1] = modulePos[m]

\* In the STATIC perspective nobody overlaps: every destination is free.
StaticInv ==
    \A m, n \in Module : m < n => StaticArea(m) \cap StaticArea(n) = {}

\* An owned module moves only for its owner; it is never displaced for
\* another process; only the owner's requests are in its owner queue.
OwnershipInv ==
    \A m \in Module :
        /\ moduleOwner[m] # NoProcess /\ Planned(m)
             => ReqOf(moveRequest[m]).process = moduleOwner[m]
        /\ \A i \in ownerQueue[m] : ReqOf(i).process = moduleOwner[m]
        /\ moduleOwner[m] = NoProcess => ownerQueue[m] = {}

\* The ownership order holds each queued or committed acquire and release
\* request once, under its module, and no other; a planned one is the
\* first of its process's there (they take effect in the order sent).
OwnershipOrderInv ==
    \A m \in Module :
        LET s == ownershipOrder[m] IN
        /\ \A j, k \in DOMAIN s : j # k => s[j] # s[k]
        /\ {s[j] : j \in DOMAIN s} =
             {i \in RequestId : /\ ReqOf(i).module = m /\ Ownership(ReqOf(i))
                               /\ requestState[i] \in {"queued", "committed"}}
        /\ Planned(m) /\ ReqOf(moveRequest[m]).module = m /\ Ownership(ReqOf(moveRequest[m]))
             => EarlierOwnership(ReqOf(moveRequest[m])) = {}

\* A process that left owns nothing and has nothing waiting to be served.
LeftInv ==
    \A p \in processLeft :
        /\ \A m \in Module : moduleOwner[m] # p
        /\ \A i \in RequestId : ReqOf(i).process = p => requestState[i] \notin {"illegal", "arrived", "queued"}

\* A withdrawn request waits nowhere and moves nothing: it is in no queue,
\* no planned move serves it, it is out of the ownership order.
CancelInv ==
    \A i \in RequestId : requestState[i] = "cancelled" =>
        /\ \A m \in Module : i \notin ownerQueue[m] \cup othersQueue[m] /\ moveRequest[m] # i
        /\ \A m \in Module : \A j \in DOMAIN ownershipOrder[m] : ownershipOrder[m][j] # i

\* Immediate and illegal requests are never queued.
NeverQueuedInv ==
    \A m \in Module : \A i \in ownerQueue[m] \cup othersQueue[m] :
        LET r == ReqOf(i) IN
        /\ "immediate" \notin r.attrs
        /\ r.dest \in Cell
        /\ ~({"acquire", "release"} \subseteq r.attrs)

\* Queue discipline: a queued request is in exactly one queue, its module's;
\* a committed request is being served by its module's planned move; every
\* planned move serves a committed request and shares its precedence, or
\* (Stepping) is a displacement still under way when the move it made room
\* for has ended (the model keeps such a request until it is gone:
\* scheduler.retire).
QueueInv ==
    /\ \A i \in RequestId :
         LET m == ReqOf(i).module IN
         /\ requestState[i] = "queued" <=> i \in ownerQueue[m] \cup othersQueue[m]
         /\ ownerQueue[m] \cap othersQueue[m] = {}
         /\ requestState[i] = "committed" <=> (Planned(m) /\ moveRequest[m] = i)
    /\ \A m \in Module : \A i \in ownerQueue[m] \cup othersQueue[m] : ReqOf(i).module = m
    /\ \A m \in Module :
         Planned(m) => /\ \/ requestState[moveRequest[m]] = "committed"
                          \/ /\ Moving(m) /\ ReqOf(moveRequest[m]).module # m
                             /\ requestState[moveRequest[m]] = "done"
                       /\ movePrec[m] < 0 /\ movePrec[m] >= precIndex
                       /\ \A n \in Module : moveRequest[n] = moveRequest[m] => movePrec[n] = movePrec[m]
    /\ \A m \in Module :   \* with Ageing, queueOrder orders exactly the module's queued requests
         IF Ageing THEN /\ {queueOrder[m][j] : j \in DOMAIN queueOrder[m]} = ownerQueue[m] \cup othersQueue[m]
                        /\ Len(queueOrder[m]) = Cardinality(ownerQueue[m] \cup othersQueue[m])
                   ELSE queueOrder[m] = << >>

\* A non_disturbing request never displaces anybody (§3.1): every planned
\* move that serves one is its own module's.
NonDisturbingInv ==
    \A m \in Module : Planned(m) /\ "non_disturbing" \in ReqOf(moveRequest[m]).attrs
                        => ReqOf(moveRequest[m]).module = m

\* Why a request is rejected (§3.1 Immediate, §3.2), stated apart from the
\* action that applies it, so that a weakened RejectRequest is caught: an
\* illegal one, or an immediate one that could not start now; never one
\* that could.
RejectRuleProp ==
    [][\A r \in Request :
         (requestState[r.id] # "rejected" /\ requestState'[r.id] = "rejected")
            => (requestState[r.id] = "illegal"
                \/ (requestState[r.id] = "arrived" /\ ~(Eligible(r) /\ Step1Path(r) # << >>)))]_vars

\* With Ageing, a queued request is committed only if the oldest available
\* request for its module is itself or has been passed over fewer than
\* Patience times (AgedFirst), stated apart from CommitMove's guard as
\* RejectRuleProp is.
AgeingRuleProp ==
    [][\A r \in Request :
         (Ageing /\ requestState[r.id] = "queued" /\ requestState'[r.id] = "committed") => AgedFirst(r)]_vars

\* ... and each such commit of another request counts one pass of the
\* oldest available one (CommitMove's requestAge'), stated apart from it.
PassCountProp ==
    [][\A r \in Request :
         LET o == OldestAvailable(r.module) IN
         (/\ Ageing /\ requestState[r.id] = "queued" /\ requestState'[r.id] = "committed"
          /\ o \notin {r.id, NoRequest})
         => requestAge'[o] = requestAge[o] + 1]_vars

\* So no request is passed over more than Patience times (AgedFirst gives
\* the turn to one that has been passed over that often): without AgedFirst
\* this fails at once, where the liveness check (ServedProp) takes minutes.
PassBoundInv == Ageing => \A i \in RequestId : requestAge[i] <= Patience

\* Meant to fail: shows that a displacement cascade of three moves (a
\* module displaced to clear the way for a displaced module) is reachable.
\* Witness (must fail, MCRouteOld): a request the displacement search
\* serves that the search before issue 15 could not.
DebugOldSearchInv ==
    \A r \in Request :
        (requestState[r.id] = "queued" /\ Eligible(r) /\ MayDisplace(r) /\ Step2Path(r) = << >> /\ Cascade(r).ok)
            => OldCascade(r).ok

DebugNoCascadeInv ==
    \A i \in RequestId : Cardinality({m \in Module : Planned(m) /\ moveRequest[m] = i}) < 3

-----------------------------------------------------------------------------
(***************************************************************************)
(* Refinement and liveness.                                                *)
(***************************************************************************)
AW == INSTANCE AbstractWorkcell WITH
        Module <- Module, Process <- Process, NoProcess <- NoProcess,
        Cell <- Cell, Shadow <- Shadow,
        modulePos <- modulePos, moduleOwner <- moduleOwner,
        inMotion <- [m \in Module |-> IF Moving(m) THEN Swept(m, RestPath(m)) ELSE {}],
        moveFor <- [m \in Module |-> IF Planned(m) THEN ReqOf(moveRequest[m]).process
                                                  ELSE NoProcess]

AbstractSpecProp == AW!Spec

\* The environment's part, assumed by the liveness properties: a motion
\* in progress eventually finishes.
MotionsFinish == \A m \in Module : WF_vars(AdvanceMove(m)) /\ WF_vars(CompleteMove(m))

\* Every committed move completes.
CompletesProp == MotionsFinish => AW!CompletesProp

\* Every request that can be satisfied is eventually served: one that is
\* available infinitely often does not stay queued for ever.
ServedProp ==
    MotionsFinish =>
        \A r \in Request : []<>Available(r) => []<>(requestState[r.id] # "queued")

\* Meant to fail: the same promise under the paper's pure availability rule
\* (Ageing = FALSE), which §3.2 admits does not guarantee equal access.
\* MCFairDebug.cfg, TLC's lasso: r1 and r1b (p1) and r2 (p2), all for
\* module 1, arrive; the daemon commits r1b (module 1 to where it stands),
\* it starts and completes, p1 sends r1b again, and so on for ever, while
\* r2 stays queued although it is available every time module 1 stops.
DebugServedProp == ServedProp
=============================================================================
