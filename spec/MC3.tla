-------------------------------- MODULE MC3 --------------------------------
(* Three modules on a 3 x 3 grid with cables west, east and north.  r1     *)
(* (module 1 to (1,1)) needs the displacement cascade of §3.3.1 step 3:    *)
(* module 3 stands on the destination, and its way out is blocked by       *)
(* module 2, so post-order: 2 to (2,0), 3 to (2,2) via (2,1), 1 to (1,1).  *)
(* r2 is non_disturbing, r3 straight_line, r4 a plain move of module 3,   *)
(* r5 an immediate move of module 2.                                       *)
EXTENDS Workcell

MCModule == {1, 2, 3}
MCCable == [m \in MCModule |-> CASE m = 1 -> "west" [] m = 2 -> "east" [] m = 3 -> "north"]
MCInitPos == [m \in MCModule |-> CASE m = 1 -> <<0, 2>> [] m = 2 -> <<2, 1>> [] m = 3 -> <<1, 1>>]
MCInitOwner == [m \in MCModule |-> NoProcess]
MCProcess == {"p1", "p2"}
MCRequest ==
    { [id |-> "r1", process |-> "p1", module |-> 1, dest |-> <<1, 1>>, attrs |-> {"notify"}],
      [id |-> "r2", process |-> "p2", module |-> 2, dest |-> <<0, 0>>, attrs |-> {"non_disturbing"}],
      [id |-> "r3", process |-> "p2", module |-> 3, dest |-> <<1, 0>>, attrs |-> {"straight_line"}],
      [id |-> "r4", process |-> "p1", module |-> 3, dest |-> <<0, 1>>, attrs |-> {"simple"}],
      [id |-> "r5", process |-> "p2", module |-> 2, dest |-> <<2, 2>>, attrs |-> {"immediate"}] }
=============================================================================
