"""The proof harness: state a claim, ask z3 for a counterexample, expect none.

A :class:`Check` is premises plus a claim. A *lemma* is proved when
``premises and not claim`` is unsat; a *wrong twin* (``twin_of`` set) is a
deliberately broken variant that z3 must refute, i.e. find a counterexample
for (sat). A lemma whose premises are themselves unsatisfiable would prove
anything, so :func:`prove` also checks that the premises have a model and
fails the lemma if they do not (vacuity).

Formulas that the code also computes are written once, over a *backend*
(:data:`Z3` or :data:`PY`): the proof evaluates them symbolically, and
``tests/test_proofs.py`` evaluates the very same functions on floats and
compares them with the model's functions, so the two cannot drift apart.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import z3

if __package__ in (None, ""):  # pragma: no cover - run as a script
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

TIMEOUT_MS = 60_000


# --- backends: one formula, two evaluations -----------------------------------

class _Z3Backend:
    name = "z3"

    @staticmethod
    def ite(c, a, b):
        return z3.If(c, a, b)

    @staticmethod
    def and_(*xs):
        return z3.And(*xs)

    @staticmethod
    def or_(*xs):
        return z3.Or(*xs)

    @staticmethod
    def not_(x):
        return z3.Not(x)

    @staticmethod
    def min(a, b):
        return z3.If(b < a, b, a)  # Python's min: the first unless the second is smaller

    @staticmethod
    def max(a, b):
        return z3.If(b > a, b, a)

    @staticmethod
    def eq(a, b):
        return a == b

    @staticmethod
    def div(a, b):
        return a / b


class _PyBackend:
    name = "py"

    @staticmethod
    def ite(c, a, b):
        return a if c else b

    @staticmethod
    def and_(*xs):
        return all(xs)

    @staticmethod
    def or_(*xs):
        return any(xs)

    @staticmethod
    def not_(x):
        return not x

    @staticmethod
    def min(a, b):
        return min(a, b)

    @staticmethod
    def max(a, b):
        return max(a, b)

    @staticmethod
    def eq(a, b):
        return a == b

    @staticmethod
    def div(a, b):
        # Both arms of an ite are evaluated: a branch not taken may divide by zero.
        return a / b if b != 0 else math.nan


Z3 = _Z3Backend()
PY = _PyBackend()


class Sqrt:
    """A square root for z3: a fresh Real s with s >= 0 and s*s = arg (when arg >= 0).

    The side conditions are collected in ``premises``; add them to the lemma.
    The guard keeps branches the formula does not take (negative arg) from
    making the premises contradictory.
    """

    def __init__(self, prefix: str = "sqrt") -> None:
        self.prefix = prefix
        self.premises: list[z3.BoolRef] = []
        self.roots: list[z3.ArithRef] = []
        self._cache: dict[int, tuple] = {}

    def __call__(self, arg):
        arg = z3.simplify(arg)
        key = arg.get_id()          # z3 hash-conses terms: one root per distinct argument
        if key in self._cache:
            return self._cache[key][1]
        s = z3.Real(f"{self.prefix}{len(self.roots)}")
        self.roots.append(s)
        self._cache[key] = (arg, s)   # keep arg alive so its id stays its own
        self.premises += [s >= 0, z3.Implies(arg >= 0, s * s == arg)]
        return s


def py_sqrt(arg: float) -> float:
    """math.sqrt for the float backend; NaN for the (untaken) branches with arg < 0."""
    return math.sqrt(arg) if arg >= 0 else math.nan


# --- checks and results -------------------------------------------------------

@dataclass(frozen=True)
class Check:
    """Premises and a claim. ``twin_of`` names the lemma a wrong twin shadows."""

    name: str
    premises: Sequence[z3.BoolRef]
    claim: z3.BoolRef
    twin_of: str | None = None
    note: str = ""          # shown after the name (e.g. the bound, the case)
    cases: Sequence[tuple[str, z3.BoolRef]] = ()   # a case split that helps z3 (checked to be exhaustive)
    changes: str = ""       # a twin whose flaw lies in premises its lemma does not have: what it changes

    @property
    def is_twin(self) -> bool:
        return self.twin_of is not None


@dataclass
class Result:
    name: str
    kind: str               # "lemma" or "twin"
    ok: bool
    status: str             # PROVED / FAILED / REFUTED / NOT REFUTED
    detail: str = ""
    seconds: float = 0.0
    twin_of: str | None = None
    note: str = ""

    def line(self) -> str:
        note = f" [{self.note}]" if self.note else ""
        if self.kind == "lemma":
            if self.ok:
                return f"PROVED {self.name}{note} ({self.seconds:.2f}s)"
            return f"FAILED {self.name}{note}: {self.detail}"
        if self.ok:
            return f"REFUTED {self.name} (as expected): {self.detail}"
        return f"NOT REFUTED {self.name} (wrong twin of {self.twin_of}): {self.detail}"


def _solver() -> z3.Solver:
    s = z3.Solver()
    s.set("timeout", TIMEOUT_MS)
    return s


def _fmt(v: z3.ExprRef) -> str:
    if z3.is_rational_value(v):
        f = v.as_fraction()
        return str(f.numerator) if f.denominator == 1 else f"{f.numerator}/{f.denominator}"
    if z3.is_algebraic_value(v):
        return v.as_decimal(6)
    return str(v)


def model_text(m: z3.ModelRef, limit: int | None = None) -> str:
    """``name=value`` for the model's constants (no functions, no internals), sorted."""
    items = []
    for d in m.decls():
        if d.arity() != 0 or "!" in d.name():
            continue
        items.append((d.name(), _fmt(m[d])))
    items.sort()
    if limit is not None and len(items) > limit:
        items = items[:limit] + [("...", f"{len(items) - limit} more")]
    return ", ".join(f"{k}={v}" for k, v in items) or "(any values)"


def prove(name: str, premises: Iterable[z3.BoolRef], claim: z3.BoolRef, note: str = "",
          cases: Sequence[tuple[str, z3.BoolRef]] = ()) -> Result:
    """PROVED when no model of the premises falsifies the claim (and the premises have a model).

    With ``cases``, the cases must cover the premises and the claim must hold
    in each; the split only helps z3 with nonlinear formulas.
    """
    premises = list(premises)
    t0 = time.perf_counter()

    def fail(detail: str) -> Result:
        return Result(name, "lemma", False, "FAILED", detail, time.perf_counter() - t0, note=note)

    s = _solver()
    s.add(*premises)
    sat_premises = s.check()
    if sat_premises != z3.sat:
        return fail(f"premises are {sat_premises} (vacuous lemma)")
    # Each case, and each antecedent of an implication the claim makes, must
    # be possible under the premises: a case or an antecedent they rule out
    # is proved for nothing (the lemma would hold of an empty set).
    for label, cond in [(f"case {label}", c) for label, c in cases] + \
            [(f"antecedent {k + 1} of the claim", a) for k, a in enumerate(antecedents(claim))]:
        s = _solver()
        s.add(*premises)
        s.add(cond)
        r = s.check()
        if r != z3.sat:
            return fail(f"{label} is {r} under the premises (vacuous)")
    goals = [("", z3.Not(claim))]
    if cases:
        goals = [("cases do not cover the premises", z3.Not(z3.Or(*[c for _, c in cases])))]
        goals += [(label, z3.And(c, z3.Not(claim))) for label, c in cases]
    for label, goal in goals:
        s = _solver()  # a fresh one: z3's incremental mode is much weaker on nonlinear goals
        s.add(*premises)
        s.add(goal)
        r = s.check()
        where = f" (case {label})" if label else ""
        if r == z3.sat:
            return fail(f"counterexample{where}: " + model_text(s.model()))
        if r != z3.unsat:
            return fail(f"z3 answered {r}{where} ({s.reason_unknown()})")
    return Result(name, "lemma", True, "PROVED", "", time.perf_counter() - t0, note=note)


def antecedents(claim: z3.BoolRef) -> list[z3.BoolRef]:
    """The antecedents of the implications a claim is made of: the claim
    itself, or the conjuncts of a conjunction, or the body of a universal,
    each ``A => B`` (nested: ``A => (C => D)`` gives A and A and C). A
    universal's antecedents keep their bound variables, so they are asked
    as existentials (some instance possible)."""
    out: list[z3.BoolRef] = []

    def walk(f, outer):
        if z3.is_and(f):
            for c in f.children():
                walk(c, outer)
        elif z3.is_implies(f):
            a, b = f.children()
            here = z3.And(*outer, a) if outer else a
            out.append(here)
            walk(b, outer + [a])
        elif z3.is_quantifier(f) and f.is_forall():
            names = [z3.Const(f.var_name(k), f.var_sort(k)) for k in range(f.num_vars())]
            body = z3.substitute_vars(f.body(), *reversed(names))
            start = len(out)
            walk(body, outer)
            out[start:] = [z3.Exists(names, a) for a in out[start:]]
    walk(claim, [])
    return out


def refute(name: str, premises: Iterable[z3.BoolRef], claim: z3.BoolRef, twin_of: str,
           note: str = "") -> Result:
    """REFUTED when z3 finds a counterexample to the wrong twin, as it must."""
    t0 = time.perf_counter()
    s = _solver()
    s.add(*premises)
    s.add(z3.Not(claim))
    r = s.check()
    dt = time.perf_counter() - t0
    if r == z3.sat:
        return Result(name, "twin", True, "REFUTED", model_text(s.model(), limit=8), dt, twin_of, note)
    return Result(name, "twin", False, "NOT REFUTED", f"z3 answered {r}", dt, twin_of, note)


def shares_premises(twin: Check, lemmas: Sequence[Check]) -> bool:
    """Every premise of one of the lemma's checks is a premise of the twin
    (the same term: z3 terms are hash-consed), literal truths aside. A twin
    then differs from its lemma where its claim does, or in premises it adds;
    refuting it under more premises is refuting it under its lemma's too."""
    def real(ps):
        return [p for p in ps if not z3.is_true(p)]
    return any(all(any(q.eq(p) for p in twin.premises) for q in real(lemma.premises)) for lemma in lemmas)


def unstated_changes(checks: Sequence[Check]) -> list[Check]:
    """The twins among ``checks`` that neither keep their lemma's premises
    nor say what they change (Check.changes)."""
    lemmas: dict[str, list[Check]] = {}
    for c in checks:
        if not c.is_twin:
            lemmas.setdefault(c.name, []).append(c)
    return [c for c in checks if c.is_twin and not c.changes and c.twin_of in lemmas
            and not shares_premises(c, lemmas[c.twin_of])]


def run_check(c: Check) -> Result:
    if c.is_twin:
        return refute(c.name, c.premises, c.claim, c.twin_of, c.note)
    return prove(c.name, c.premises, c.claim, c.note, c.cases)


def main(checks: Callable[[], list[Check]]) -> int:
    """Run one proof module's checks on its own (``python proofs/<module>.py``)."""
    failed = 0
    for c in checks():
        r = run_check(c)
        print(r.line(), flush=True)
        failed += not r.ok
    return 1 if failed else 0


def lin(x0, x1, y0, y1, x, B):
    """The value on a piece at x: contour.Contour._on_piece's formula."""
    return B.ite(B.eq(y0, y1), y0, y0 + B.div((y1 - y0) * (x - x0), x1 - x0))
