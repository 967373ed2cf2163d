"""Lemma 5, swept-contour soundness (§4.2.3; model/contour.py ``sweep_pieces``).

An obstacle box moves linearly from box0 to box1 while t runs over [0, 1].
With ``A_t = a_t - hw``, ``B_t = b_t + hw``, ``C_t = c_t - hh`` (all linear
in t) it forbids ``{(x, y): exists t, A_t < x < B_t and y > C_t}``. The
function g that sweep_pieces builds (restated branch for branch by
:func:`sweep_terms`, and evaluated the way contour.from_pieces evaluates
contiguous pieces by :func:`sweep_value`) is

- conservative: for every t and every x the box at t covers, x is in g's
  domain and g(x) <= C_t;
- tight: for every x in the domain and every eps > 0 some t in [0, 1] has a
  box covering x with C_t < g(x) + eps (so g is the infimum of C_t over the
  times that cover x: the exact lower boundary of the swept region). The
  existential is discharged by an explicit witness (:func:`witness`: the
  time the covering interval of x starts, nudged inside by less than eps);
  z3 checks that the witness covers x and is within eps, for all inputs.
  (Left to z3's own quantifier instantiation the same claim times out.)

Proved in one go and then once per case the code distinguishes (flat
C0 == C1; lower end first with A1 < A0, with B1 > B0, shrinking; ends
swapped, C1 < C0). Boxes are arbitrary (a0 < b0, a1 < b1, not necessarily
of equal width).
"""

from __future__ import annotations

import sys
from pathlib import Path

if __package__ in (None, ""):  # pragma: no cover - run as a script
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import z3

from proofs.common import PY, Z3, Check, lin, main


def sweep_terms(box0, box1, hw, hh, B=PY, *, left=True, swap=True, flat_hull=False):
    """sweep_pieces' pieces as [(present, x0, x1, y0, y1)], in order, left to right.

    The keyword flags build the wrong twins: ``left=False`` drops the left
    slope, ``swap=False`` skips making end 0 the lower one, ``flat_hull``
    makes the whole hull flat at the lower C.
    """
    A0, B0, C0 = box0[0] - hw, box0[1] + hw, box0[2] - hh
    A1, B1, C1 = box1[0] - hw, box1[1] + hw, box1[2] - hh
    if swap:
        s = C1 < C0
        A0, B0, C0, A1, B1, C1 = (B.ite(s, A1, A0), B.ite(s, B1, B0), B.ite(s, C1, C0),
                                  B.ite(s, A0, A1), B.ite(s, B0, B1), B.ite(s, C0, C1))
    flat = B.eq(C0, C1)
    if flat_hull:
        flat = True if B is PY else z3.BoolVal(True)
    return [
        (B.and_(B.not_(flat), A1 < A0, left), A1, A0, C1, C0),
        (True if B is PY else z3.BoolVal(True),
         B.ite(flat, B.min(A0, A1), A0), B.ite(flat, B.max(B0, B1), B0), C0, C0),
        (B.and_(B.not_(flat), B1 > B0), B0, B1, C0, C1),
    ]


def sweep_pieces_formula(box0, box1, hw, hh):
    """The pieces as a plain list, on floats: what contour.sweep_pieces must return."""
    return [tuple(p[1:]) for p in sweep_terms(box0, box1, hw, hh, PY) if p[0]]


def sweep_value(terms, x, B=PY):
    """(covered, g(x)) for contiguous pieces evaluated as contour.from_pieces does.

    Inside a piece: the linear value. At the joint between two present
    pieces: the next piece's left value (from_pieces' point value).
    """
    (pl, l0, l1, ly0, ly1), (_, m0, m1, my0, _), (pr, r0, r1, ry0, ry1) = terms
    in_left = B.and_(pl, l0 < x, x < l1)
    in_right = B.and_(pr, r0 < x, x < r1)
    at_left_joint = B.and_(pl, B.eq(x, m0))
    at_right_joint = B.and_(pr, B.eq(x, r0))
    in_mid = B.and_(m0 < x, x < m1)
    covered = B.or_(in_left, in_mid, in_right, at_left_joint, at_right_joint)
    value = B.ite(in_left, lin(l0, l1, ly0, ly1, x, B),
                  B.ite(in_right, lin(r0, r1, ry0, ry1, x, B),
                        B.ite(at_right_joint, ry0, my0)))
    return covered, value


def witness(box0, box1, hw, hh, x, eps, B=Z3):
    """A time t in [0, 1] whose box covers x with C_t < g(x) + eps (for x in g's domain).

    Worked out in the normalised order (end 0 the lower), then mapped back:
    when sweep_pieces swapped the ends, normalised t' is original 1 - t'.
    """
    A0, B0, C0 = box0[0] - hw, box0[1] + hw, box0[2] - hh
    A1, B1, C1 = box1[0] - hw, box1[1] + hw, box1[2] - hh
    s = C1 < C0
    A0, B0, C0, A1, B1, C1 = (B.ite(s, A1, A0), B.ite(s, B1, B0), B.ite(s, C1, C0),
                              B.ite(s, A0, A1), B.ite(s, B0, B1), B.ite(s, C0, C1))
    half = lambda u, v, w: B.min(B.min(u, v), w) / 2
    # Flat: t = 0 or 1 if that box covers x, else the time the box's middle passes x.
    M0, M1 = (A0 + B0) / 2, (A1 + B1) / 2
    flat = B.ite(B.and_(A0 < x, x < B0), 0, B.ite(B.and_(A1 < x, x < B1), 1, (x - M0) / (M1 - M0)))
    # Left slope (A1 < x <= A0): the left side passes x at t0; go a little further.
    tl = (A0 - x) / (A0 - A1)
    gap_b = B.ite(B1 < B0, (B0 + tl * (B1 - B0) - x) / (B0 - B1), 1)
    left = tl + half(1 - tl, eps / (C1 - C0), gap_b)
    # Right slope (B0 <= x < B1): the right side passes x at t0.
    tr = (x - B0) / (B1 - B0)
    gap_a = B.ite(A1 > A0, (x - (A0 + tr * (A1 - A0))) / (A1 - A0), 1)
    right = tr + half(1 - tr, eps / (C1 - C0), gap_a)
    t = B.ite(B.eq(C0, C1), flat,
              B.ite(B.and_(A0 < x, x < B0), 0,
                    B.ite(B.and_(A1 < A0, x <= A0), left, right)))
    return B.ite(s, 1 - t, t)


def _box(name):
    return z3.Reals(" ".join(f"{name}{k}" for k in "abcd"))


def checks() -> list[Check]:
    box0, box1 = _box("p"), _box("q")
    hw, hh, x, t, eps = z3.Reals("hw hh x t eps")
    at = lambda k: box0[k] + t * (box1[k] - box0[k])
    At, Bt, Ct = at(0) - hw, at(1) + hw, at(2) - hh
    covers = z3.And(0 <= t, t <= 1, At < x, x < Bt)
    base = [box0[0] < box0[1], box1[0] < box1[1], hw >= 0]

    def claims(**flags):
        covered, g = sweep_value(sweep_terms(box0, box1, hw, hh, Z3, **flags), x, Z3)
        conservative = z3.Implies(covers, z3.And(covered, g <= Ct))
        tw = witness(box0, box1, hw, hh, x, eps, Z3)
        tight = z3.Implies(z3.And(covered, eps > 0),
                           z3.substitute(z3.And(covers, Ct < g + eps), (t, tw)))
        # For the twins: no witness, the existential itself (z3 must show no t works).
        exists = z3.Implies(z3.And(covered, eps > 0), z3.Exists([t], z3.And(covers, Ct < g + eps)))
        return conservative, tight, exists

    conservative, tight, _ = claims()
    A0, B0, C0 = box0[0] - hw, box0[1] + hw, box0[2] - hh
    A1, B1, C1 = box1[0] - hw, box1[1] + hw, box1[2] - hh
    cases = [
        ("all cases", z3.BoolVal(True)),
        ("C0 == C1", C0 == C1),
        ("C0 < C1, A1 < A0", z3.And(C0 < C1, A1 < A0)),
        ("C0 < C1, B1 > B0", z3.And(C0 < C1, B1 > B0)),
        ("C0 < C1, shrinking", z3.And(C0 < C1, A1 >= A0, B1 <= B0)),
        ("C1 < C0 (swapped)", C1 < C0),
    ]
    # Where x lies (normalised order): the regions the witness distinguishes; a split for z3.
    terms = sweep_terms(box0, box1, hw, hh, Z3)
    (pl, l0, l1, _, _), (_, m0, m1, _, _), (pr, r0, r1, _, _) = terms
    regions = [("left slope", z3.And(pl, l0 < x, x <= l1)), ("flat part", z3.And(m0 < x, x < m1)),
               ("right slope", z3.And(pr, r0 <= x, x < r1)),
               ("not covered", z3.Not(sweep_value(terms, x, Z3)[0]))]
    # A level sweep, or one whose notch only shrinks, is one flat piece:
    # it has no slopes to split on (every case of a split must be possible).
    flat_only = {"C0 == C1", "C0 < C1, shrinking"}
    out = []
    for label, case in cases:
        split = [r for r in regions if label not in flat_only or "slope" not in r[0]]
        out.append(Check("sweep.conservative", base + [case], conservative, note=label))
        out.append(Check("sweep.tight", base + [case], tight, note=label + "; witness given",
                         cases=split))
    out += [
        Check("sweep.twin_no_left_slope", base, claims(left=False)[0], twin_of="sweep.conservative"),
        Check("sweep.twin_no_swap", base, claims(swap=False)[0], twin_of="sweep.conservative"),
        Check("sweep.twin_flat_hull", base, claims(flat_hull=True)[2], twin_of="sweep.tight"),
    ]
    return out


if __name__ == "__main__":
    sys.exit(main(checks))
