------------------------------- MODULE MCEdge -------------------------------
(* Two modules on one cable edge, which cannot pass each other (§3.3.1     *)
(* step 3, the children's order).  A 3 x 5 grid: module 1 (north) at     *)
(* (2,4); modules 2 and 3 (west) at (1,2) and (1,3), 3 above 2.  r1 takes *)
(* module 1 to (0,2), across both west cables: both must go down, and 3   *)
(* must pass where 2 stands.  In module order, 2 would go first, to the   *)
(* nearest clear cell (1,1), and then stand in 3's way; farthest first,  *)
(* 3 goes first and takes 2 along as its own child: post-order 2 to      *)
(* (1,0), 3 to (1,1), 1 to (0,2).  r2 then moves module 3 back up.        *)
EXTENDS Workcell

MCModule == {1, 2, 3}
MCCable == [m \in MCModule |-> CASE m = 1 -> "north" [] m = 2 -> "west" [] m = 3 -> "west"]
MCInitPos == [m \in MCModule |-> CASE m = 1 -> <<2, 4>> [] m = 2 -> <<1, 2>> [] m = 3 -> <<1, 3>>]
MCInitOwner == [m \in MCModule |-> NoProcess]
MCProcess == {"p1", "p2"}
MCRequest ==
    { [id |-> "r1", process |-> "p1", module |-> 1, dest |-> <<0, 2>>, attrs |-> {"notify"}],
      [id |-> "r2", process |-> "p2", module |-> 3, dest |-> <<2, 3>>, attrs |-> {}] }

\* Once queued, r1 is served: its cascade is found whichever request goes first.
R1ServedProp == MotionsFinish => [](requestState["r1"] = "queued" => <>(requestState["r1"] = "done"))
=============================================================================
