----------------------------- MODULE TraceCheck -----------------------------
(***************************************************************************)
(* TLC as the judge of the model's own runs (verify/tracecheck.py).        *)
(*                                                                         *)
(* Tr is a sequence of traces; each trace is a sequence of records of the  *)
(* spec's variables, the model's states mapped by the abstraction          *)
(* function.  TraceNext steps from one state of a trace to the next only   *)
(* if that step is a step of the spec's Next; a trace's last state         *)
(* stutters.  So a step of the model that Next does not allow leaves TLC   *)
(* without a successor, which it reports as a deadlock.  A module          *)
(* Trace<MC> extends its configuration's MC module and this one, defines   *)
(* the traces as a constant TrData (evaluated once) and checks            *)
(* TraceInit(TrData) and TraceNext(TrData).                                *)
(***************************************************************************)
EXTENDS Workcell

VARIABLES
    t,    \* which trace is being checked
    i     \* the position in that trace

TraceInit(Tr) ==
    /\ t \in 1 .. Len(Tr)
    /\ i = 1
    /\ modulePos = Tr[t][1].modulePos
    /\ moduleOwner = Tr[t][1].moduleOwner
    /\ movePath = Tr[t][1].movePath
    /\ moveStarted = Tr[t][1].moveStarted
    /\ movePrec = Tr[t][1].movePrec
    /\ moveRequest = Tr[t][1].moveRequest
    /\ moveProgress = Tr[t][1].moveProgress
    /\ ownerQueue = Tr[t][1].ownerQueue
    /\ othersQueue = Tr[t][1].othersQueue
    /\ queueOrder = Tr[t][1].queueOrder
    /\ requestState = Tr[t][1].requestState
    /\ precIndex = Tr[t][1].precIndex
    /\ notified = Tr[t][1].notified
    /\ requestAge = Tr[t][1].requestAge
    /\ ownershipOrder = Tr[t][1].ownershipOrder
    /\ processLeft = Tr[t][1].processLeft

TraceNext(Tr) ==
    \/ /\ i < Len(Tr[t])
       /\ t' = t
       /\ i' = i + 1
       /\ modulePos' = Tr[t][i + 1].modulePos
       /\ moduleOwner' = Tr[t][i + 1].moduleOwner
       /\ movePath' = Tr[t][i + 1].movePath
       /\ moveStarted' = Tr[t][i + 1].moveStarted
       /\ movePrec' = Tr[t][i + 1].movePrec
       /\ moveRequest' = Tr[t][i + 1].moveRequest
       /\ moveProgress' = Tr[t][i + 1].moveProgress
       /\ ownerQueue' = Tr[t][i + 1].ownerQueue
       /\ othersQueue' = Tr[t][i + 1].othersQueue
       /\ queueOrder' = Tr[t][i + 1].queueOrder
       /\ requestState' = Tr[t][i + 1].requestState
       /\ precIndex' = Tr[t][i + 1].precIndex
       /\ notified' = Tr[t][i + 1].notified
       /\ requestAge' = Tr[t][i + 1].requestAge
       /\ ownershipOrder' = Tr[t][i + 1].ownershipOrder
       /\ processLeft' = Tr[t][i + 1].processLeft
       /\ Next
    \/ /\ i = Len(Tr[t])
       /\ UNCHANGED <<vars, t, i>>
=============================================================================
