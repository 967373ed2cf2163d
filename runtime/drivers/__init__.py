"""Controller drivers behind one seam (tether.runtime.drivers.controller).

``simulated``: the kinematic simulator of paper §7 in this process, the
default. The daemon talks to whichever driver it is given, never to
hardware directly.
"""
