------------------------------- MODULE MCLeave ------------------------------
(* A process leaving on the 3 x 3 grid of MC2.  p1 acquires module 1 and   *)
(* later releases it; p2 wants module 1 too and moves module 2.  Either    *)
(* process may leave at any time: before its acquire is sent, while it is  *)
(* queued, committed or moving, or while p1 owns module 1; and either may  *)
(* withdraw a request of its own that is not yet committed.               *)
EXTENDS Workcell

MCModule == {1, 2}
MCCable == [m \in MCModule |-> IF m = 1 THEN "south" ELSE "north"]
MCInitPos == [m \in MCModule |-> IF m = 1 THEN <<0, 1>> ELSE <<2, 1>>]
MCInitOwner == [m \in MCModule |-> NoProcess]
MCProcess == {"p1", "p2"}
MCRequest ==
    { [id |-> "a1", process |-> "p1", module |-> 1, dest |-> <<0, 0>>, attrs |-> {"acquire"}],
      [id |-> "a2", process |-> "p1", module |-> 1, dest |-> <<1, 0>>, attrs |-> {"release"}],
      [id |-> "b1", process |-> "p2", module |-> 1, dest |-> <<0, 1>>, attrs |-> {"simple"}],
      [id |-> "b2", process |-> "p2", module |-> 2, dest |-> <<1, 1>>, attrs |-> {"simple"}] }
=============================================================================
