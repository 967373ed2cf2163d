------------------------------- MODULE MCPrec -------------------------------
(* Precedence in the IN_PROGRESS perspective (§3.3.2), on a 5 x 2 grid.     *)
(* Module 2 (north cable) stands across the grid and retracts; module 1     *)
(* (south cable) wants to cross to the far side, so its move is committed   *)
(* in the STATIC perspective and waits for module 2; module 3 (north cable) *)
(* then commits a move that parks on module 1's way. Module 3's move has    *)
(* the lower precedence: it may start only once module 1's committed path, *)
(* which its IN_PROGRESS perspective sweeps, has been travelled. Without   *)
(* that clause module 3 parks first and module 1 can never finish          *)
(* (ConsistentInv).                                                         *)
EXTENDS Workcell

MCModule == {1, 2, 3}
MCCable == [m \in MCModule |-> IF m = 1 THEN "south" ELSE "north"]
MCInitPos == [m \in MCModule |-> CASE m = 1 -> <<0, 0>> [] m = 2 -> <<2, 0>> [] OTHER -> <<3, 1>>]
MCInitOwner == [m \in MCModule |-> NoProcess]
MCProcess == {"p1", "p2", "p3"}
MCRequest ==
    { [id |-> "a", process |-> "p1", module |-> 1, dest |-> <<4, 0>>, attrs |-> {"non_disturbing"}],
      [id |-> "b", process |-> "p2", module |-> 2, dest |-> <<2, 1>>, attrs |-> {"simple"}],
      [id |-> "c", process |-> "p3", module |-> 3, dest |-> <<3, 0>>, attrs |-> {"non_disturbing"}] }

\* A witness that precedence matters (MCPrecDebug.cfg, expected to fail): a
\* committed move that may not start only because a committed move of higher
\* precedence will sweep its way; without moving modules in the way.
AheadOnly(m) == Swept(m, movePath[m]) \cap UNION {IF Moving(n) THEN Swept(n, movePath[n]) ELSE Shadow(n, modulePos[n])
                                                    : n \in Module \ {m}} = {}
DebugPrecedenceInv == ~\E m \in Module : Committed(m) /\ AheadOnly(m) /\ ~StartCheck(m)
=============================================================================
