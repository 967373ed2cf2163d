"""tether.runtime: the imperative shell around tether.model.

Everything that touches time, hardware, sockets or files lives here. Rules
about the workcell (geometry, kinematics, scheduling) stay in tether.model
and are called, never re-implemented.
"""
