------------------------------ MODULE MCEdgeStep ------------------------------
(* MCEdge's world, run with Stepping = TRUE (MCEdgeStep.cfg): motions advance   *)
(* cell by cell.  A module of its own so that conformance, which extends *)
(* a configuration's module by its name, finds it.                       *)
EXTENDS MCEdge
=============================================================================
