-------------------------------- MODULE MC2 --------------------------------
(* Two modules on a 3 x 3 grid, cables south and north, two processes.     *)
(* Requests: an L-shaped move, a move that must wait for the other module, *)
(* an illegal destination, an immediate request.                           *)
EXTENDS Workcell

MCModule == {1, 2}
MCCable == [m \in MCModule |-> IF m = 1 THEN "south" ELSE "north"]
MCInitPos == [m \in MCModule |-> IF m = 1 THEN <<0, 1>> ELSE <<2, 1>>]
MCInitOwner == [m \in MCModule |-> NoProcess]
MCProcess == {"p1", "p2"}
MCRequest ==
    { [id |-> "r1", process |-> "p1", module |-> 1, dest |-> <<2, 0>>, attrs |-> {"notify"}],
      [id |-> "r2", process |-> "p2", module |-> 2, dest |-> <<1, 0>>, attrs |-> {"simple"}],
      [id |-> "r3", process |-> "p2", module |-> 2, dest |-> <<3, 0>>, attrs |-> {"simple"}],
      [id |-> "r4", process |-> "p1", module |-> 1, dest |-> <<1, 1>>, attrs |-> {"immediate"}] }
\* MC2Bug.cfg overrides the IN_PROGRESS check with this one (StartCheck <- NoCheck):
\* committed moves start at once, to show that NoOverlapInv catches it.
NoCheck(m) == TRUE
=============================================================================
