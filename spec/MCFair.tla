------------------------------- MODULE MCFair -------------------------------
(* Equal access (§3.2).  p1 may send its two requests for module 1 again *)
(* and again (Reissue), p2 has one; module 2 stands still.  Under the pure *)
(* availability rule (MCFairDebug.cfg, Ageing = FALSE) TLC finds the lasso *)
(* r1, r2, r1b arrive; r1b (module 1 to where it stands) is committed,     *)
(* started, completed and sent again, for ever, while r2 stays queued      *)
(* although it is available every time module 1 stops: DebugServedProp     *)
(* fails.  With the ageing rule (MCFair.cfg) ServedProp holds.             *)
EXTENDS Workcell

MCModule == {1, 2}
MCCable == [m \in MCModule |-> IF m = 1 THEN "south" ELSE "north"]
MCInitPos == [m \in MCModule |-> IF m = 1 THEN <<0, 1>> ELSE <<2, 1>>]
MCInitOwner == [m \in MCModule |-> NoProcess]
MCProcess == {"p1", "p2"}
MCRequest ==
    { [id |-> "r1", process |-> "p1", module |-> 1, dest |-> <<0, 0>>, attrs |-> {"simple"}],
      [id |-> "r1b", process |-> "p1", module |-> 1, dest |-> <<0, 1>>, attrs |-> {"simple"}],
      [id |-> "r2", process |-> "p2", module |-> 1, dest |-> <<1, 0>>, attrs |-> {"notify"}] }
=============================================================================
