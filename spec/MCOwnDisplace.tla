---------------------------- MODULE MCOwnDisplace ----------------------------
(* An owned module is never displaced for another process (§3.2), on a    *)
(* 3 x 2 grid: module 1 (north cable), owned by p1 from the start, stands *)
(* across the grid between module 2 (south cable) and its destination.    *)
(* p2's request could be met by displacing module 1 (a retraction to      *)
(* (1, 1)), which it may not do while p1 owns the module: it waits until  *)
(* p1 itself retracts module 1 (and releases it), and then goes. p2's     *)
(* immediate request for module 1 is rejected while p1 owns it.           *)
EXTENDS Workcell

MCModule == {1, 2}
MCCable == [m \in MCModule |-> IF m = 1 THEN "north" ELSE "south"]
MCInitPos == [m \in MCModule |-> IF m = 1 THEN <<1, 0>> ELSE <<0, 0>>]
MCInitOwner == [m \in MCModule |-> IF m = 1 THEN "p1" ELSE NoProcess]
MCProcess == {"p1", "p2"}
MCRequest ==
    { [id |-> "d", process |-> "p2", module |-> 2, dest |-> <<2, 0>>, attrs |-> {"simple"}],
      [id |-> "e", process |-> "p1", module |-> 1, dest |-> <<1, 1>>, attrs |-> {"release"}],
      [id |-> "f", process |-> "p2", module |-> 1, dest |-> <<1, 1>>, attrs |-> {"immediate"}] }
=============================================================================
