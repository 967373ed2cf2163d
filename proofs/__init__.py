"""z3 proofs of the geometric and kinematic lemmas tether's model relies on.

Each module states its lemmas over the reals (``proofs/common.py`` has the
harness); ``proofs/run.py`` runs them all. See ``proofs/README.md``.
"""
