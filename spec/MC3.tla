-------------------------------- MODULE MC3 --------------------------------
(* Three modules on a 4 x 3 grid with cables west, south and north.  r1    *)
(* (module 1, west, from (1,0) to (1,2)) needs the displacement cascade of *)
(* §3.3.1 step 3: module 3 (north) stands on the destination; module 1's *)
(* lowest path runs along column 0, and the nearest place for module 3    *)
(* clear of it, (2,2), is module 2's (south), so post-order: 2 to (2,1),  *)
(* 3 to (2,2), 1 to (1,2) by (0,0) and (0,2).                            *)
(* r2 is non_disturbing, r3 straight_line, r4 a plain move of module 3,   *)
(* r5 an immediate move of module 2.                                       *)
EXTENDS Workcell

MCModule == {1, 2, 3}
MCCable == [m \in MCModule |-> CASE m = 1 -> "west" [] m = 2 -> "south" [] m = 3 -> "north"]
MCInitPos == [m \in MCModule |-> CASE m = 1 -> <<1, 0>> [] m = 2 -> <<2, 2>> [] m = 3 -> <<1, 2>>]
MCInitOwner == [m \in MCModule |-> NoProcess]
MCProcess == {"p1", "p2"}
MCRequest ==
    { [id |-> "r1", process |-> "p1", module |-> 1, dest |-> <<1, 2>>, attrs |-> {"notify"}],
      [id |-> "r2", process |-> "p2", module |-> 2, dest |-> <<3, 0>>, attrs |-> {"non_disturbing"}],
      [id |-> "r3", process |-> "p2", module |-> 3, dest |-> <<1, 1>>, attrs |-> {"straight_line"}],
      [id |-> "r4", process |-> "p1", module |-> 3, dest |-> <<0, 2>>, attrs |-> {"simple"}],
      [id |-> "r5", process |-> "p2", module |-> 2, dest |-> <<2, 1>>, attrs |-> {"immediate"}] }
=============================================================================
