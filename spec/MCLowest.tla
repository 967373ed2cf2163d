------------------------------ MODULE MCLowest ------------------------------
(* Three modules on a 3 x 3 grid: 1 and 2 with cables south, 3 north.  r1  *)
(* takes module 1 from (0,0) to (1,0), under module 2 (south, at (1,2)).   *)
(* Module 2 is displaced to (2,0); its way there along its cable edge,     *)
(* (1,2) -> (1,0) -> (2,0), passes under module 3 (north, at (2,1)), where *)
(* the planner's first path, across row 2, would cross module 3's cable    *)
(* and find no place for it: R1ServedProp fails if the search's path is    *)
(* not the lowest one (the spec mutant route-planner-first).               *)
EXTENDS Workcell

MCModule == {1, 2, 3}
MCCable == [m \in MCModule |-> CASE m = 1 -> "south" [] m = 2 -> "south" [] m = 3 -> "north"]
MCInitPos == [m \in MCModule |-> CASE m = 1 -> <<0, 0>> [] m = 2 -> <<1, 2>> [] m = 3 -> <<2, 1>>]
MCInitOwner == [m \in MCModule |-> NoProcess]
MCProcess == {"p1", "p2"}
MCRequest ==
    { [id |-> "r1", process |-> "p1", module |-> 1, dest |-> <<1, 0>>, attrs |-> {"notify"}],
      [id |-> "r2", process |-> "p2", module |-> 3, dest |-> <<0, 2>>, attrs |-> {"simple"}] }

\* Once queued, r1 is served.
R1ServedProp == MotionsFinish => [](requestState["r1"] = "queued" => <>(requestState["r1"] = "done"))
=============================================================================
