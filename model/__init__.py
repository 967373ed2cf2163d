"""tether.model: the executable reference model.

Pure Python, deterministic: no I/O, no clock, no threads, no globals. The
runtime drives robots with exactly this code; the tests check it against the
TLA+ specification in spec/ and against independent oracles.
"""
