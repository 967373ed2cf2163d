------------------------------ MODULE MCOwnDisplaceStep ------------------------------
(* MCOwnDisplace's world, run with Stepping = TRUE (MCOwnDisplaceStep.cfg): motions advance   *)
(* cell by cell.  A module of its own so that conformance, which extends *)
(* a configuration's module by its name, finds it.                       *)
EXTENDS MCOwnDisplace
=============================================================================
