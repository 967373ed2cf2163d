-------------------------- MODULE AbstractWorkcell --------------------------
(***************************************************************************)
(* What must hold in a shared tethered workcell, whatever the scheduler    *)
(* does (paper §3.1, §3.2; docs/design.md §1):                                  *)
(*                                                                         *)
(*  - modules never overlap: a stationary module occupies its shadow, a    *)
(*    moving one the region it may sweep until it stops, and no two of     *)
(*    these regions share a cell (DisjointInv);                            *)
(*  - a module owned by a process moves only for that process, and only   *)
(*    the process a move was made for can take or give up ownership        *)
(*    (OwnershipInv, the guards of Commit/Begin/Finish);                   *)
(*  - every committed move eventually completes, provided motions finish   *)
(*    (CompletesProp, stated here, proved of the protocol in Workcell).    *)
(*                                                                         *)
(* The region a moving module sweeps is abstract: any set of cells that    *)
(* contains its shadow at the start and at the end.  Commit and Begin      *)
(* constrain the primed region instead of choosing it from SUBSET Cell, so *)
(* this module is written to be the target of Workcell's refinement        *)
(* mapping (Workcell!AbstractSpecProp), not to be model-checked alone.     *)
(***************************************************************************)
EXTENDS FiniteSets

CONSTANTS
    Module,       \* the robot modules
    Process,      \* the client processes
    NoProcess,    \* "no process": owner of an unowned module, beneficiary of no move
    Cell,         \* the cells of the platen
    Shadow(_, _)  \* Shadow(m, c): the cells m occupies standing at c (footprint plus cable strip)

VARIABLES
    modulePos,    \* modulePos[m]: where m stands (its origin while it moves)
    moduleOwner,  \* moduleOwner[m]: the process that owns m, or NoProcess
    inMotion,     \* inMotion[m]: the cells m may sweep until it stops; {} when m is not moving
    moveFor       \* moveFor[m]: the process m's committed or moving move is made for; NoProcess when m has none

vars == <<modulePos, moduleOwner, inMotion, moveFor>>

\* The cells m occupies now: its swept region while moving, else its shadow.
Occupied(m) == IF inMotion[m] # {} THEN inMotion[m] ELSE Shadow(m, modulePos[m])

DisjointInv ==
    \A m, n \in Module : m # n => Occupied(m) \cap Occupied(n) = {}

OwnershipInv ==
    \A m \in Module :
        moduleOwner[m] # NoProcess /\ moveFor[m] # NoProcess => moveFor[m] = moduleOwner[m]

TypeOK ==
    /\ modulePos \in [Module -> Cell]
    /\ moduleOwner \in [Module -> Process \cup {NoProcess}]
    /\ inMotion \in [Module -> SUBSET Cell]
    /\ moveFor \in [Module -> Process \cup {NoProcess}]

Init ==
    /\ modulePos \in [Module -> Cell]
    /\ moduleOwner \in [Module -> Process \cup {NoProcess}]
    /\ inMotion = [m \in Module |-> {}]
    /\ moveFor = [m \in Module |-> NoProcess]
    /\ DisjointInv

\* The daemon commits moves of the modules in M for process p; none of them
\* has a move yet and none is owned by another process.  Some may begin at
\* once (§3.3.1 step 1), each sweeping a region clear of every other module.
Commit(M, p) ==
    /\ M # {}
    /\ \A m \in M : moveFor[m] = NoProcess /\ inMotion[m] = {}
                    /\ moduleOwner[m] \in {NoProcess, p}
    /\ moveFor' = [m \in Module |-> IF m \in M THEN p ELSE moveFor[m]]
    /\ \A m \in Module \ M : inMotion'[m] = inMotion[m]
    /\ \A m \in M : inMotion'[m] = {} \/ Shadow(m, modulePos[m]) \subseteq inMotion'[m]
    /\ DisjointInv'
    /\ UNCHANGED <<modulePos, moduleOwner>>

\* A committed move begins: m starts sweeping a region clear of every other module.
Begin(m) ==
    /\ moveFor[m] # NoProcess
    /\ inMotion[m] = {}
    /\ moduleOwner[m] \in {NoProcess, moveFor[m]}
    /\ inMotion'[m] # {}
    /\ Shadow(m, modulePos[m]) \subseteq inMotion'[m]
    /\ \A n \in Module \ {m} : inMotion'[n] = inMotion[n]
    /\ DisjointInv'
    /\ UNCHANGED <<modulePos, moduleOwner, moveFor>>

\* The owners m may have once its move for p ends: unchanged, p (an
\* ownership request of p), or nobody (a release by p, the owner).
OwnerAfter(m, p) ==
    {moduleOwner[m], p} \cup (IF moduleOwner[m] = p THEN {NoProcess} ELSE {})

\* A motion ends: m stops somewhere inside the region it swept.
Finish(m) ==
    /\ inMotion[m] # {}
    /\ \E c \in Cell :
          /\ Shadow(m, c) \subseteq inMotion[m]
          /\ modulePos' = [modulePos EXCEPT ![m] = c]
    /\ \E o \in OwnerAfter(m, moveFor[m]) : moduleOwner' = [moduleOwner EXCEPT ![m] = o]
    /\ inMotion' = [inMotion EXCEPT ![m] = {}]
    /\ moveFor' = [moveFor EXCEPT ![m] = NoProcess]

\* A moving module leaves cells behind: the region it may still sweep
\* shrinks, and still holds a place it may stop at.
Progress(m) ==
    /\ inMotion[m] # {}
    /\ inMotion'[m] \subseteq inMotion[m]
    /\ \E c \in Cell : Shadow(m, c) \subseteq inMotion'[m]
    /\ \A n \in Module \ {m} : inMotion'[n] = inMotion[n]
    /\ UNCHANGED <<modulePos, moduleOwner, moveFor>>

\* Process p leaves: nobody owns what it owned.
Leave(p) ==
    /\ moduleOwner' = [m \in Module |-> IF moduleOwner[m] = p THEN NoProcess ELSE moduleOwner[m]]
    /\ UNCHANGED <<modulePos, inMotion, moveFor>>

Next ==
    \/ \E p \in Process : Leave(p)
    \/ \E M \in SUBSET Module, p \in Process : Commit(M, p)
    \/ \E m \in Module : Begin(m)
    \/ \E m \in Module : Progress(m)
    \/ \E m \in Module : Finish(m)

Spec == Init /\ [][Next]_vars

\* Every committed move eventually completes (Workcell checks it assuming
\* that motions finish, the environment's part).
CompletesProp ==
    \A m \in Module : (moveFor[m] # NoProcess) ~> (moveFor[m] = NoProcess)
=============================================================================
