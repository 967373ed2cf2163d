------------------------------- MODULE MCOwn -------------------------------
(* Ownership with three processes on the 3 x 3 grid of MC2.  p1 acquires  *)
(* module 1, moves it, releases it; p2's request for module 1 waits in the *)
(* others queue while p1 owns it; p3 moves module 2, which may not displace*)
(* module 1 while p1 owns it, and sends a release it has no right to.      *)
EXTENDS Workcell

MCModule == {1, 2}
MCCable == [m \in MCModule |-> IF m = 1 THEN "south" ELSE "north"]
MCInitPos == [m \in MCModule |-> IF m = 1 THEN <<0, 1>> ELSE <<2, 1>>]
MCInitOwner == [m \in MCModule |-> NoProcess]
MCProcess == {"p1", "p2", "p3"}
MCRequest ==
    { [id |-> "a1", process |-> "p1", module |-> 1, dest |-> <<0, 0>>, attrs |-> {"acquire"}],
      [id |-> "a2", process |-> "p1", module |-> 1, dest |-> <<1, 0>>, attrs |-> {"notify"}],
      [id |-> "a3", process |-> "p1", module |-> 1, dest |-> <<1, 1>>, attrs |-> {"release"}],
      [id |-> "b1", process |-> "p2", module |-> 1, dest |-> <<0, 1>>, attrs |-> {"simple"}],
      [id |-> "c1", process |-> "p3", module |-> 2, dest |-> <<1, 1>>, attrs |-> {"simple"}],
      [id |-> "c2", process |-> "p3", module |-> 1, dest |-> <<0, 0>>, attrs |-> {"release"}] }

\* p1's acquire (a1) and release (a3) take effect in the order sent: once
\* both are done, p1 no longer owns module 1. (Served on availability
\* alone, the release could go first and leave module 1 owned for good.)
ReleasedLastInv ==
    requestState["a1"] = "done" /\ requestState["a3"] = "done" => moduleOwner[1] # "p1"
\* MCOwnBug.cfg overrides the order of ownership requests with this one
\* (InOrder <- AnyOrder), to show that ReleasedLastInv catches it.
AnyOrder(r) == TRUE
=============================================================================
