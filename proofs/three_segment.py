"""Lemma 6, three-segment completeness (§5; model/planner.py, Contour.minimum).

``three_segment.completeness`` models the contour f as an *uninterpreted
function* and uses only the hypograph property (a point is free iff
y <= f(x)): if start (xs, ys) and goal (xg, yg) are free and reachable, the
floor m is a lower bound of f on the closed interval between xs and xg, and
m >= y_min (the planner's split test passed), then with the planner's height
y* = max(min(ys, yg, m), y_min) every point of the path
(xs, ys) -> (xs, y*) -> (xg, y*) -> (xg, yg) is free and reachable, and the
path is monotone in x (reasonable, §4.2.3).

``three_segment.minimum_lower_bound`` closes the gap to the code: for a
piecewise-linear contour with K = 3 pieces (symbolic breakpoints, point
values and one-sided limits, as contour.Contour stores them), the value
Contour.minimum(x0, x1) computes (restated branch for branch by
:func:`minimum`) is at most f(z) for every z in [x0, x1]. So the planner's
``floor`` is a valid m above.
"""

from __future__ import annotations

import sys
from pathlib import Path

if __package__ in (None, ""):  # pragma: no cover - run as a script
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import z3

from proofs.common import PY, Z3, Check, lin, main

K_PIECES = 3


def retract_height(ys, yg, floor, ymin, B=PY):
    """planner.plan: y = max(min(s[1], g[1], floor), view.ymin)."""
    return B.max(B.min(B.min(ys, yg), floor), ymin)


def value_at(xs, pv, yl, yr, x, B=PY):
    """Contour.value_at for x in the domain: the point value at a breakpoint, else the piece's line."""
    v = pv[-1]
    for i in range(len(yl) - 1, -1, -1):
        v = B.ite(B.and_(xs[i] < x, x < xs[i + 1]), lin(xs[i], xs[i + 1], yl[i], yr[i], x, B), v)
    for j in range(len(xs) - 1, -1, -1):
        v = B.ite(B.eq(x, xs[j]), pv[j], v)
    return v


def minimum(xs, pv, yl, yr, x0, x1, B=PY, piece_ends=True):
    """Contour.minimum(x0, x1) for x0 <= x1: end values, breakpoints strictly inside,
    and both clipped ends of every piece crossed."""
    best = B.min(value_at(xs, pv, yl, yr, x0, B), value_at(xs, pv, yl, yr, x1, B))
    for j in range(len(xs)):
        best = B.ite(B.and_(x0 < xs[j], xs[j] < x1), B.min(best, pv[j]), best)
    if piece_ends:
        for p in range(len(yl)):
            u, v = B.max(xs[p], x0), B.min(xs[p + 1], x1)
            cand = B.min(B.min(best, lin(xs[p], xs[p + 1], yl[p], yr[p], u, B)),
                         lin(xs[p], xs[p + 1], yl[p], yr[p], v, B))
            best = B.ite(B.and_(xs[p + 1] > x0, xs[p] < x1, u < v), cand, best)
    return best


def checks() -> list[Check]:
    f = z3.Function("f", z3.RealSort(), z3.RealSort())
    xs, ys, xg, yg, ymin, ymax, m, z, px, py = z3.Reals("xs ys xg yg ymin ymax m z px py")
    between = lambda u: z3.And(z3.If(xs < xg, xs, xg) <= u, u <= z3.If(xs < xg, xg, xs))
    free_ends = [ymin <= ys, ys <= ymax, ymin <= yg, yg <= ymax, ys <= f(xs), yg <= f(xg)]
    floor = z3.ForAll([z], z3.Implies(between(z), m <= f(z)))

    def on_path(ystar):
        return z3.Or(z3.And(px == xs, ystar <= py, py <= ys),
                     z3.And(between(px), py == ystar),
                     z3.And(px == xg, ystar <= py, py <= yg))

    ystar = retract_height(ys, yg, m, ymin, Z3)
    good = z3.And(py <= f(px), ymin <= py, py <= ymax, between(px))
    prem = free_ends + [floor, m >= ymin]
    no_floor = retract_height(ys, yg, ys, ymin, Z3)  # min(ys, yg): the contour ignored

    X = z3.Reals(" ".join(f"X{i}" for i in range(K_PIECES + 1)))
    pv = z3.Reals(" ".join(f"pv{i}" for i in range(K_PIECES + 1)))
    yl = z3.Reals(" ".join(f"yl{i}" for i in range(K_PIECES)))
    yr = z3.Reals(" ".join(f"yr{i}" for i in range(K_PIECES)))
    x0, x1 = z3.Reals("x0 x1")
    contour = [X[i] < X[i + 1] for i in range(K_PIECES)] + [X[0] <= x0, x0 <= x1, x1 <= X[-1], x0 <= z, z <= x1]
    lower = minimum(X, pv, yl, yr, x0, x1, Z3) <= value_at(X, pv, yl, yr, z, Z3)
    lower_bp = minimum(X, pv, yl, yr, x0, x1, Z3, piece_ends=False) <= value_at(X, pv, yl, yr, z, Z3)
    where_z = ([(f"z = X{j}", z == X[j]) for j in range(K_PIECES + 1)]
               + [(f"X{p} < z < X{p + 1}", z3.And(X[p] < z, z < X[p + 1])) for p in range(K_PIECES)])
    return [
        Check("three_segment.completeness", prem + [on_path(ystar)], good, note="f uninterpreted (hypograph)"),
        Check("three_segment.minimum_lower_bound", contour, lower, note=f"{K_PIECES} linear pieces",
              cases=where_z),
        Check("three_segment.twin_height_ignores_contour", prem + [on_path(no_floor)], good,
              twin_of="three_segment.completeness",
              changes="the path runs at min(ys, yg), the contour's floor ignored, not at the retraction height"),
        Check("three_segment.twin_no_split_check", free_ends + [floor, on_path(ystar)], good,
              twin_of="three_segment.completeness",
              changes="no split check: the floor is not known to be at least y_min"),
        Check("three_segment.twin_minimum_breakpoints_only", contour, lower_bp,
              twin_of="three_segment.minimum_lower_bound"),
    ]


if __name__ == "__main__":
    sys.exit(main(checks))
