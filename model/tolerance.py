"""The one tolerance rule: when two lengths, places or times count as the same.

Real coordinates come from clients, from the controller and from the
arithmetic of the virtual frames (§4.1); none of them is exact, and no
answer of tether may depend on a float round trip being bit-exact. So every
comparison of positions or times in the model, the scheduler, the validator
and the tests goes through this module, and there is one rule:

* **Lengths.** ``LENGTH = 1e-6`` mm (one nanometre). Two places within
  ``LENGTH`` of each other (on each axis) are the same place: a path starts
  where its module is, ends at its destination, a module has arrived. Two
  shadows *collide* when they overlap by more than ``LENGTH`` in both
  directions; overlapping by ``LENGTH`` or less in either direction is
  *touching*, which is allowed (docs/design.md §1: collisions need positive area).
  A footprint may poke out of the workspace by up to ``LENGTH``.
* **Times.** ``TIME = 1e-6`` s (one microsecond). Two instants within
  ``TIME`` are the same instant: a completion at the time the kinematics
  give, one cascade's commits at one time.

Why these values. Float rounding on the largest platen in range (100 m,
``LIMITS``), over the few dozen operations from a scenario's numbers to a
shadow in a virtual frame and back, is below 1e-9 mm, three orders of
magnitude under ``LENGTH``; a Sawyer motor's resolution (about 1 µm, 1e-3
mm) is three orders above it. So ``LENGTH`` never hides a real collision and
never turns rounding into one. A servo cycle is about 1 ms, a thousand times
``TIME``, while float rounding on simulated times up to a year (3e7 s) is
below 1e-8 s.

What a user can rely on: a planned path starts exactly at the module's
position and ends exactly at the requested destination (by construction,
not within tolerance); the model's own contacts (a retraction to the
contour, a displaced module parked beside another) are made at overlap 0,
so they sit ``LENGTH`` away from the collision threshold; an input placed
within rounding of the threshold itself (an overlap of 1e-6 mm ± 1e-12)
may be judged either way.
"""

from __future__ import annotations

LENGTH = 1e-6   # mm
TIME = 1e-6     # s


def same_length(a: float, b: float) -> bool:
    """Two lengths or coordinates within LENGTH."""
    return abs(a - b) <= LENGTH


def same_point(p: tuple[float, float], q: tuple[float, float]) -> bool:
    """Two places within LENGTH on each axis."""
    return abs(p[0] - q[0]) <= LENGTH and abs(p[1] - q[1]) <= LENGTH


def same_time(a: float, b: float) -> bool:
    """Two instants within TIME."""
    return abs(a - b) <= TIME


def later(a: float, b: float) -> bool:
    """``a`` is after ``b`` by more than TIME."""
    return a - b > TIME


def deeper(depth: float) -> bool:
    """An overlap of this depth (along one axis) is more than touching."""
    return depth > LENGTH


def boxes_collide(a: tuple[float, float, float, float], b: tuple[float, float, float, float]) -> bool:
    """Two boxes ``(x0, y0, x1, y1)`` overlap by more than LENGTH in both directions."""
    return (min(a[2], b[2]) - max(a[0], b[0]) > LENGTH
            and min(a[3], b[3]) - max(a[1], b[1]) > LENGTH)
