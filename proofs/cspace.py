"""Lemma 1, C-space reduction (§4.1; DESIGN §2; model/contour.py ``notch``).

In the planning module's virtual frame its cable runs SOUTH, so its shadow
with centre (x, y) and half extents ``hw = w/2 + cl``, ``hh = h/2 + cl`` is
``[x - hw, x + hw] x [0, y + hh]`` (world.shadow_of, clipped to the
workspace). An obstacle box ``[a, b] x [c, d]`` overlaps it with positive
area (world.Rect.overlaps) iff ``a - hw < x < b + hw`` and ``y > c - hh``:
exactly the open notch ``contour.notch`` returns. So the planning module is
a point, and each obstacle forbids the region above a flat notch.

With the one tolerance rule (tolerance.py: colliding is overlapping by more
than L both ways), the same holds for the notch narrowed by L along x, with
the centre allowed L above it along y: what cspace._contribution builds
(``tolerant_notch``) and View.point_free tests.

Two forms: the brief's (box inside the workspace, shadow unclipped), and the
code's (view() builds the notch from the *unclipped* virtual box of
cspace.virtual_box, while the shadows that really collide are clipped to the
workspace; the planning module is reachable, its footprint inside).
"""

from __future__ import annotations

import sys
from pathlib import Path

if __package__ in (None, ""):  # pragma: no cover - run as a script
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import z3

from proofs.common import PY, Z3, Check, main


def half_extents(w, h, cl):
    """cspace.view: the planning module's half extents, clearance included."""
    return (w / 2.0 + cl, h / 2.0 + cl)


def notch_formula(box, hw, hh):
    """What contour.notch must return for an obstacle box (a, b, c, d)."""
    a, b, c, _ = box
    return (a - hw, b + hw, c - hh)


def overlaps(r, q, B=PY):
    """world.Rect.overlaps on (x0, y0, x1, y1) tuples: positive-area intersection."""
    return B.and_(r[0] < q[2], q[0] < r[2], r[1] < q[3], q[1] < r[3])


def clip(r, W, H, B=PY):
    """world.shadow_of's clipping to the workspace [0, W] x [0, H]."""
    return (B.max(r[0], 0.0), B.max(r[1], 0.0), B.min(r[2], W), B.min(r[3], H))


def planning_shadow(x, y, hw, hh, W, H, B=PY):
    """shadow_of(footprint grown by cl, SOUTH): x-range of the footprint, y from 0 to the top."""
    fx0, fy0, fx1, fy1 = x - hw, y - hh, x + hw, y + hh
    x0, _, x1, y1 = clip((fx0, fy0, fx1, fy1), W, H, B)
    return (x0, 0.0, x1, y1)


def in_notch(x, y, n, B=PY):
    lo, hi, v = n
    return B.and_(lo < x, x < hi, y > v)


def tolerant_notch(box, hw, hh, L):
    """What cspace._contribution builds for a standing obstacle: the notch
    with the planning module's half width narrowed by the tolerance
    (tolerance.LENGTH); a point is then free when y <= value + L."""
    return notch_formula(box, hw - L, hh)


def in_tolerant_notch(x, y, n, L, B=PY):
    lo, hi, v = n
    return B.and_(lo < x, x < hi, y > v + L)


def collide(r, q, L, B=PY):
    """tolerance.boxes_collide / world.Rect.overlaps on (x0, y0, x1, y1):
    overlapping by more than L in both directions."""
    return B.and_(B.min(r[2], q[2]) - B.max(r[0], q[0]) > L, B.min(r[3], q[3]) - B.max(r[1], q[1]) > L)


def checks() -> list[Check]:
    x, y, w, h, cl, W, H = z3.Reals("x y w h cl W H")
    a, b, c, d = z3.Reals("a b c d")
    hw, hh = half_extents(w, h, cl)
    box = (a, b, c, d)          # contour/geometry order: x range, then y range
    rect = (a, c, b, d)         # world.Rect order: (x0, y0, x1, y1)
    sizes = [w > 0, h > 0, cl >= 0]

    # The brief's form: obstacle inside the workspace, shadow [x-hw, x+hw] x [0, y+hh].
    inside = [0 <= a, a < b, 0 <= c, c < d, y + hh > 0]
    mine = (x - hw, 0, x + hw, y + hh)
    plain = overlaps(mine, rect, Z3) == in_notch(x, y, notch_formula(box, hw, hh), Z3)

    # The code's form: clipped shadows, unclipped virtual box, reachable planning module.
    ws = [W > 0, H > 0]
    reachable = [w / 2 <= x, x <= W - w / 2, h / 2 <= y, y <= H - h / 2]
    meets = [a < b, c < d, a < W, b > 0, c < H, d > 0]   # the box's clipped shadow has area
    real = overlaps(planning_shadow(x, y, hw, hh, W, H, Z3), clip(rect, W, H, Z3), Z3)
    clipped = real == in_notch(x, y, notch_formula(box, hw, hh), Z3)

    # Wrong twins: the clearance dropped from the half extents; touching counted as overlap.
    no_clear = real == in_notch(x, y, notch_formula(box, w / 2, h / 2), Z3)
    lo, hi, v = notch_formula(box, hw, hh)
    closed = overlaps(mine, rect, Z3) == z3.And(lo <= x, x <= hi, y >= v)
    # The one tolerance rule (tolerance.py): colliding means overlapping by
    # more than L both ways; the kernel's notch is narrowed by L along x and
    # lets the centre L above it along y. Premises: shadows wider and taller
    # than L (modules are at least 1 mm, L is 1e-6 mm).
    L = z3.Real("L")
    thick = [L > 0, w > L, h > L]
    tolerant = collide(mine, rect, L, Z3) == in_tolerant_notch(x, y, tolerant_notch(box, hw, hh, L), L, Z3)
    inside_t = [0 <= a, b - a > L, 0 <= c, d - c > L, y + hh > L]
    real_t = collide(planning_shadow(x, y, hw, hh, W, H, Z3), clip(rect, W, H, Z3), L, Z3)
    clip_box = clip(rect, W, H, Z3)
    meets_t = [clip_box[2] - clip_box[0] > L, clip_box[3] - clip_box[1] > L]
    tolerant_clipped = real_t == in_tolerant_notch(x, y, tolerant_notch(box, hw, hh, L), L, Z3)
    # Wrong twins: the notch not narrowed (touching along x counted as a collision).
    unnarrowed = collide(mine, rect, L, Z3) == in_tolerant_notch(x, y, notch_formula(box, hw, hh), L, Z3)
    strict_y = real_t == in_notch(x, y, tolerant_notch(box, hw, hh, L), Z3)
    return [
        Check("cspace.reduction_tolerant", sizes + thick + inside_t, tolerant),
        Check("cspace.reduction_tolerant_clipped", sizes + thick + ws + reachable + meets + meets_t, tolerant_clipped),
        Check("cspace.twin_tolerance_only_along_y", sizes + thick + inside_t, unnarrowed,
              twin_of="cspace.reduction_tolerant"),
        Check("cspace.twin_tolerance_only_along_x", sizes + thick + ws + reachable + meets + meets_t, strict_y,
              twin_of="cspace.reduction_tolerant_clipped"),
        Check("cspace.reduction", sizes + inside, plain),
        Check("cspace.reduction_clipped", sizes + ws + reachable + meets, clipped),
        Check("cspace.twin_no_clearance", sizes + ws + reachable + meets, no_clear,
              twin_of="cspace.reduction_clipped"),
        Check("cspace.twin_touching_collides", sizes + inside, closed, twin_of="cspace.reduction"),
    ]


if __name__ == "__main__":
    sys.exit(main(checks))
