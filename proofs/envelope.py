"""Lemma 3, lower envelope and merge soundness (§4.2.4; model/contour.py).

(a) ``envelope.pointwise``: with N flat notches ``(lo_i, hi_i, v_i)`` on open
intervals and the ceiling Y, a point (x, y) is free of every notch
(``not (lo_i < x < hi_i and y > v_i)``) and under the ceiling iff
``y <= E(x)``, where E(x) is the lowest notch *strictly* containing x, or Y
(:func:`envelope_value`, what ``flat_envelope(...).value_at`` returns; the
test checks that). Bounded: N = 4 notches with symbolic ends and values.

(b) ``envelope.merge_piece``: one step of ``contour.merge``, on a common
interval (x, nx) where f runs linearly from fu to fv and g from gu to gv:
the pieces merge emits (the lower one; or, when the differences
d0 = fu - gu, d1 = fv - gv have strictly opposite signs, a split at
t = d0 / (d0 - d1)) have, at every point of the interval and at the
crossing, the value min(f, g). Over the reals the crossing lies strictly
inside the interval, so merge's rounding fallback is never the one taken.
Since ``envelope`` is a tree of merges and min is associative, the whole
contour is the pointwise minimum of the obstacles' functions.
"""

from __future__ import annotations

import sys
from pathlib import Path

if __package__ in (None, ""):  # pragma: no cover - run as a script
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import z3

from proofs.common import PY, Z3, Check, lin, main

N_NOTCHES = 4


def envelope_value(notches, ceiling, x, B=PY):
    """The lowest notch strictly containing x, or the ceiling (flat_envelope's point value)."""
    e = ceiling
    for lo, hi, v in notches:
        e = B.ite(B.and_(lo < x, x < hi), B.min(e, v), e)
    return e


def free_of(notches, ceiling, x, y, B=PY, strict=True):
    inside = (lambda lo, hi: B.and_(lo < x, x < hi)) if strict else (lambda lo, hi: B.and_(lo <= x, x <= hi))
    return B.and_(y <= ceiling, *[B.not_(B.and_(inside(lo, hi), y > v)) for lo, hi, v in notches])


def merge_step(x, nx, fu, fv, gu, gv, B=PY, crossing=None):
    """The pieces contour.merge emits for one common interval: [(x0, x1, y0, y1, "f"|"g")].

    For the z3 backend every branch is kept and guarded; use :func:`merged_value`.
    """
    d0, d1 = fu - gu, fv - gv
    t = B.div(d0, d0 - d1) if crossing is None else crossing(d0, d1)
    xc = x + t * (nx - x)
    yc = fu + t * (fv - fu)
    return d0, d1, t, xc, yc


def merged_value(x, nx, fu, fv, gu, gv, p, B=PY, crossing=None):
    """Value at p (x < p < nx) of what merge builds on (x, nx), branch for branch."""
    d0, d1, t, xc, yc = merge_step(x, nx, fu, fv, gu, gv, B, crossing)
    f_only = lin(x, nx, fu, fv, p, B)
    g_only = lin(x, nx, gu, gv, p, B)
    f_then_g = B.ite(p < xc, lin(x, xc, fu, yc, p, B), B.ite(B.eq(p, xc), yc, lin(xc, nx, yc, gv, p, B)))
    g_then_f = B.ite(p < xc, lin(x, xc, gu, yc, p, B), B.ite(B.eq(p, xc), yc, lin(xc, nx, yc, fv, p, B)))
    fallback = B.ite(fu + fv <= gu + gv, f_only, g_only)
    split = B.ite(B.and_(x < xc, xc < nx), B.ite(d0 < 0.0, f_then_g, g_then_f), fallback)
    return B.ite(B.and_(d0 <= 0.0, d1 <= 0.0), f_only, B.ite(B.and_(d0 >= 0.0, d1 >= 0.0), g_only, split))


def checks() -> list[Check]:
    x, y, Y = z3.Reals("x y Y")
    notches = [z3.Reals(f"lo{i} hi{i} v{i}") for i in range(N_NOTCHES)]
    E = envelope_value(notches, Y, x, Z3)
    pointwise = free_of(notches, Y, x, y, Z3) == (y <= E)
    closed = free_of(notches, Y, x, y, Z3, strict=False) == (y <= E)

    x0, x1, fu, fv, gu, gv, s = z3.Reals("x0 x1 fu fv gu gv s")
    p = x0 + s * (x1 - x0)
    prem = [x0 < x1, 0 < s, s < 1]
    fp, gp = fu + s * (fv - fu), gu + s * (gv - gu)
    want = z3.If(gp < fp, gp, fp)
    merge_ok = merged_value(x0, x1, fu, fv, gu, gv, p, Z3) == want
    d0, d1, t, xc, _ = merge_step(x0, x1, fu, fv, gu, gv, Z3)
    opposite = z3.Not(z3.Or(z3.And(d0 <= 0, d1 <= 0), z3.And(d0 >= 0, d1 >= 0)))
    inside = z3.Implies(opposite, z3.And(x0 < xc, xc < x1))
    split = [(f"{sign}, {where}", z3.And(sign_c, where_c))
             for sign, sign_c in (("f below", z3.And(d0 <= 0, d1 <= 0)), ("g below", z3.And(d0 >= 0, d1 >= 0)),
                                  ("f then g", z3.And(d0 < 0, d1 > 0)), ("g then f", z3.And(d0 > 0, d1 < 0)))
             for where, where_c in (("before t", s < t), ("at t", s == t), ("after t", s > t))]
    wrong_t = merged_value(x0, x1, fu, fv, gu, gv, p, Z3, crossing=lambda a, b: b / (b - a)) == want
    return [
        Check("envelope.pointwise", [], pointwise, note=f"{N_NOTCHES} notches + ceiling"),
        Check("envelope.merge_piece", prem, merge_ok, cases=split),
        Check("envelope.merge_crossing_inside", [x0 < x1], inside),
        Check("envelope.twin_closed_notches", [], closed, twin_of="envelope.pointwise"),
        Check("envelope.twin_crossing_from_wrong_end", prem, wrong_t, twin_of="envelope.merge_piece"),
        # merge without its sign test: a crossing "inside" whenever the ends differ.
        Check("envelope.twin_crossing_without_sign_test", [x0 < x1, d0 != d1], z3.And(x0 < xc, xc < x1),
              twin_of="envelope.merge_crossing_inside"),
    ]


if __name__ == "__main__":
    sys.exit(main(checks))
