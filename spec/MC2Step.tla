------------------------------ MODULE MC2Step ------------------------------
(* MC2's world, run with Stepping = TRUE (MC2Step.cfg): motions advance   *)
(* cell by cell.  A module of its own so that conformance, which extends *)
(* a configuration's module by its name, finds it.                       *)
EXTENDS MC2
=============================================================================
