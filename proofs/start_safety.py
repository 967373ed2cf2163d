"""Lemma 8, start safety (§3.3.2; model/scheduler.py ``placements``, ``start_move``).

Abstraction: a module's *region* is an arbitrary set of cells (an
uninterpreted sort, so any shape: boxes, swept hulls, unions). Each module
has its current region ``cur`` and the region its planned move sweeps
``sw`` (the rest of its path, from where it is now: cur is inside sw).
A module is MOVING, COMMITTED (with its move ahead of the one considered or
not) or neither. What a module occupies while moves are in progress is sw
if it is moving, else cur.

Claim: if what the modules occupy is pairwise disjoint, and a committed
move k is started because its swept region is disjoint from every other
module's region in k's IN_PROGRESS perspective (moving: sw; committed and
ahead of k: sw; everything else: cur), then after k starts (k occupies its
sw) the occupied regions are still pairwise disjoint.

Bound: none on the number of modules or the shape of regions: modules are
an uninterpreted sort too, and the formula is in the decidable EPR
fragment (only universally quantified premises over uninterpreted sorts),
which z3 decides. ``start_safety.bounded`` states the same for exactly
four modules with regions as z3 sets (arrays) of cells, as a cross-check.
Not modelled: time (regions are the whole rest of each motion, as the
scheduler's swept shadows are), geometry (any regions), the precedence
order (``ahead`` is arbitrary: the claim holds whatever precedence says).
"""

from __future__ import annotations

import sys
from pathlib import Path

if __package__ in (None, ""):  # pragma: no cover - run as a script
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import z3

from proofs.common import PY, Z3, Check, main

N_BOUNDED = 4


def sweeps_in_progress(moving, committed, ahead, B):
    """Whether a module counts by its swept region in another move's
    IN_PROGRESS perspective (§3.2): it is moving, or committed ahead of the
    move considered. One formula: the lemmas below use it over z3, and
    :func:`in_progress_region` (which tests/test_proofs.py compares with
    scheduler.placements) over floats."""
    return B.or_(moving, B.and_(committed, ahead))


def in_progress_region(moving: bool, committed: bool, ahead: bool) -> str:
    """Which region a module has in another move's IN_PROGRESS perspective (§3.2)."""
    return "swept" if sweeps_in_progress(moving, committed, ahead, PY) else "current"


def _unbounded(skip_moving_sweeps=False, only_moving=False):
    Module = z3.DeclareSort("Module")
    Cell = z3.DeclareSort("Cell")
    cur = z3.Function("cur", Module, Cell, z3.BoolSort())
    sw = z3.Function("sw", Module, Cell, z3.BoolSort())
    moving = z3.Function("moving", Module, z3.BoolSort())
    committed = z3.Function("committed", Module, z3.BoolSort())
    ahead = z3.Function("ahead", Module, z3.BoolSort())
    k = z3.Const("k", Module)
    i, j = z3.Consts("i j", Module)
    c = z3.Const("c", Cell)

    def occ(m, x, started=False):
        mov = z3.Or(moving(m), m == k) if started else moving(m)
        return z3.If(mov, sw(m, x), cur(m, x))

    def persp(m, x):
        sweeps = sweeps_in_progress(moving(m), committed(m), ahead(m), Z3)
        if skip_moving_sweeps:
            sweeps = z3.And(committed(m), ahead(m), z3.Not(moving(m)))
        return z3.If(sweeps, sw(m, x), cur(m, x))

    guard_over = (lambda m: moving(m)) if only_moving else (lambda m: z3.BoolVal(True))
    prem = [
        z3.ForAll([i, c], z3.Implies(cur(i, c), sw(i, c))),
        z3.ForAll([i], z3.Not(z3.And(moving(i), committed(i)))),
        committed(k),
        z3.ForAll([i, j, c], z3.Implies(i != j, z3.Not(z3.And(occ(i, c), occ(j, c))))),
        z3.ForAll([j, c], z3.Implies(z3.And(j != k, guard_over(j)), z3.Not(z3.And(sw(k, c), persp(j, c))))),
    ]
    claim = z3.ForAll([i, j, c], z3.Implies(i != j, z3.Not(z3.And(occ(i, c, True), occ(j, c, True)))))
    return prem, claim


def _bounded(n: int = N_BOUNDED, skip_moving_sweeps=False):
    Cell = z3.DeclareSort("Cell")
    S = z3.SetSort(Cell)
    cur = [z3.Const(f"cur{m}", S) for m in range(n)]
    sw = [z3.Const(f"sw{m}", S) for m in range(n)]
    moving = [z3.Bool(f"moving{m}") for m in range(n)]
    committed = [z3.Bool(f"committed{m}") for m in range(n)]
    ahead = [z3.Bool(f"ahead{m}") for m in range(n)]
    empty = z3.EmptySet(Cell)
    disjoint = lambda a, b: z3.SetIntersect(a, b) == empty
    k = 0
    occ = [z3.If(moving[m], sw[m], cur[m]) for m in range(n)]
    occ2 = [sw[m] if m == k else occ[m] for m in range(n)]
    sweeps = [sweeps_in_progress(moving[m], committed[m], ahead[m], Z3) for m in range(n)]
    if skip_moving_sweeps:
        sweeps = [z3.And(committed[m], ahead[m]) for m in range(n)]
    persp = [z3.If(sweeps[m], sw[m], cur[m]) for m in range(n)]
    prem = ([z3.IsSubset(cur[m], sw[m]) for m in range(n)]
            + [z3.Not(z3.And(moving[m], committed[m])) for m in range(n)] + [committed[k]]
            + [disjoint(occ[i], occ[j]) for i in range(n) for j in range(i + 1, n)]
            + [disjoint(sw[k], persp[j]) for j in range(n) if j != k])
    claim = z3.And(*[disjoint(occ2[i], occ2[j]) for i in range(n) for j in range(i + 1, n)])
    return prem, claim


MOVING_WHERE_THEY_STAND = "the perspective checked counts moving modules where they stand, not by their sweep"


def checks() -> list[Check]:
    prem, claim = _unbounded()
    bp, bc = _bounded()
    return [
        Check("start_safety.unbounded", prem, claim, note="any number of modules, arbitrary regions (EPR)"),
        Check("start_safety.bounded", bp, bc, note=f"{N_BOUNDED} modules, regions as z3 sets of cells"),
        Check("start_safety.twin_moving_at_current_position", *_unbounded(skip_moving_sweeps=True),
              twin_of="start_safety.unbounded", changes=MOVING_WHERE_THEY_STAND),
        Check("start_safety.twin_bounded_moving_at_current_position", *_bounded(skip_moving_sweeps=True),
              twin_of="start_safety.bounded", note=f"{N_BOUNDED} modules", changes=MOVING_WHERE_THEY_STAND),
        Check("start_safety.twin_check_only_moving", *_unbounded(only_moving=True),
              twin_of="start_safety.unbounded",
              changes="the start check looks at moving modules only"),
    ]


if __name__ == "__main__":
    sys.exit(main(checks))
