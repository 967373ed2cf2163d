------------------------------- MODULE MCRoute -------------------------------
(* Three modules on a 4 x 3 grid: modules 1 and 2 with cables south, 3     *)
(* north.  r1 takes module 1 from (0,1) to (1,2), where module 3's cable   *)
(* (north, at (1,0)) runs.  The displacement search moves module 3 out of  *)
(* the way; the search before issue 15 took the planner's first path      *)
(* around the fixed modules and the nearest place clear of everybody, and  *)
(* found no place for module 2 (DebugOldSearchInv fails: MCRouteOld).  r2  *)
(* is a plain move of module 2 that competes for the same cells.           *)
EXTENDS Workcell

MCModule == {1, 2, 3}
MCCable == [m \in MCModule |-> CASE m = 1 -> "south" [] m = 2 -> "south" [] m = 3 -> "north"]
MCInitPos == [m \in MCModule |-> CASE m = 1 -> <<0, 1>> [] m = 2 -> <<2, 2>> [] m = 3 -> <<1, 0>>]
MCInitOwner == [m \in MCModule |-> NoProcess]
MCProcess == {"p1", "p2"}
MCRequest ==
    { [id |-> "r1", process |-> "p1", module |-> 1, dest |-> <<1, 2>>, attrs |-> {"notify"}],
      [id |-> "r2", process |-> "p2", module |-> 2, dest |-> <<3, 1>>, attrs |-> {"simple"}] }
\* Once queued, r1 is served (with the search before issue 15 it waits for
\* ever whenever it is sent before r2 has moved module 2 away).
R1ServedProp == MotionsFinish => [](requestState["r1"] = "queued" => <>(requestState["r1"] = "done"))
=============================================================================
