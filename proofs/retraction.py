"""Lemma 4, retraction safety (§5; DESIGN §2 "the free space is a hypograph").

Moving down (toward the own cable) from a free point never collides:

- ``retraction.hypograph``: for any contour f (an uninterpreted function:
  no shape assumed), y <= f(x) and y_min <= y' <= y give y' <= f(x).
- ``retraction.notches``: the same straight from the obstacles, N = 4
  notches and the ceiling (free = outside every open notch's epigraph).
- ``retraction.shadow_subset``: in the shadow form, with the cable SOUTH, the
  planning shadow at (x, y') is inside the shadow at (x, y) (clipped as
  world.shadow_of clips), hence any obstacle box overlapping the former
  overlaps the latter.
- ``retraction.vertical_segment``: Contour.segment_free's test for a
  vertical segment, max(py, qy) <= f(px), makes every point of it free.
"""

from __future__ import annotations

import sys
from pathlib import Path

if __package__ in (None, ""):  # pragma: no cover - run as a script
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import z3

from proofs.common import Z3, Check, main
from proofs.cspace import clip, overlaps, planning_shadow
from proofs.envelope import free_of

N_NOTCHES = 4


def vertical_free(py, qy, f_at_x, B=Z3, eps=0.0):
    """Contour.segment_free for px == qx: max(py, qy) <= f(px) + LENGTH (LENGTH = 0 over the reals)."""
    return B.max(py, qy) <= f_at_x + eps


def checks() -> list[Check]:
    f = z3.Function("f", z3.RealSort(), z3.RealSort())
    x, y, y2, ymin, ymax, Y = z3.Reals("x y y2 ymin ymax Y")
    hyp = [y <= f(x), ymin <= y2, y2 <= y]
    hypograph = y2 <= f(x)
    upward = [y <= f(x), y <= y2, y2 <= ymax]

    notches = [z3.Reals(f"lo{i} hi{i} v{i}") for i in range(N_NOTCHES)]
    nprem = [free_of(notches, Y, x, y, Z3), y2 <= y]
    notch_claim = free_of(notches, Y, x, y2, Z3)
    # Twin: obstacles that forbid the region *below* (a NORTH cable taken as SOUTH).
    below = lambda yy: z3.And(*[z3.Not(z3.And(lo < x, x < hi, yy < v)) for lo, hi, v in notches])

    hw, hh, W, H, a, b, c, d = z3.Reals("hw hh W H a b c d")
    sprem = [hw > 0, hh > 0, W > 0, H > 0, hh <= y2, y2 <= y, y <= H - hh, hw <= x, x <= W - hw]
    lo_s, hi_s = planning_shadow(x, y2, hw, hh, W, H, Z3), planning_shadow(x, y, hw, hh, W, H, Z3)
    subset = lambda r, q: z3.And(q[0] <= r[0], r[2] <= q[2], q[1] <= r[1], r[3] <= q[3])
    rect = (a, c, b, d)
    shadow_claim = z3.And(subset(lo_s, hi_s), z3.Implies(overlaps(lo_s, rect, Z3), overlaps(hi_s, rect, Z3)))
    # Twin: the strip running to the top edge instead (the wrong frame): moving down grows it.
    north = lambda yy: clip((x - hw, yy - hh, x + hw, H), W, H, Z3)
    north_claim = subset(north(y2), north(y))

    py, qy, r = z3.Reals("py qy r")
    vprem = [vertical_free(py, qy, f(x)), z3.Or(z3.And(py <= r, r <= qy), z3.And(qy <= r, r <= py))]
    lower_only = [z3.If(qy < py, qy, py) <= f(x), vprem[1]]
    return [
        Check("retraction.hypograph", hyp, hypograph, note="f uninterpreted"),
        Check("retraction.notches", nprem, notch_claim, note=f"{N_NOTCHES} notches + ceiling"),
        Check("retraction.shadow_subset", sprem, shadow_claim),
        Check("retraction.vertical_segment", vprem, r <= f(x)),
        Check("retraction.twin_retract_upward", upward, y2 <= f(x), twin_of="retraction.hypograph",
              changes="y2 above y, not below it: the retraction goes upward"),
        Check("retraction.twin_obstacles_below", [below(y), y2 <= y], below(y2), twin_of="retraction.notches",
              changes="free of obstacles that forbid the region below them (a north cable taken as south)"),
        Check("retraction.twin_cable_north", sprem, north_claim, twin_of="retraction.shadow_subset"),
        Check("retraction.twin_check_lower_end", lower_only, r <= f(x), twin_of="retraction.vertical_segment",
              changes="only the segment's lower end is checked, in place of the whole-segment check"),
    ]


if __name__ == "__main__":
    sys.exit(main(checks))
