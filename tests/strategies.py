"""Hypothesis strategies shared by the tests: workspaces, modules, worlds."""

from __future__ import annotations

import math

from hypothesis import strategies as st

from tether.model.world import Edge, Module, Workspace

edges = st.sampled_from(list(Edge))


@st.composite
def workspaces(draw, min_side: float = 300.0, max_side: float = 2000.0) -> Workspace:
    w = draw(st.integers(int(min_side), int(max_side)))
    h = draw(st.integers(int(min_side), int(max_side)))
    clearance = draw(st.sampled_from([0.0, 0.0, 1.0, 2.5]))
    return Workspace(float(w), float(h), clearance)


@st.composite
def modules(draw, workspace: Workspace, ident: str = "m", snap: bool = True) -> Module:
    """A module that fits; positions often snapped to the edges (boundary cases)."""
    w = float(draw(st.integers(10, int(min(workspace.width, workspace.height) // 3))))
    h = float(draw(st.integers(10, int(min(workspace.width, workspace.height) // 3))))
    tool = (float(draw(st.integers(-int(w // 2), int(w // 2)))),
            float(draw(st.integers(-int(h // 2), int(h // 2)))))
    cx = draw(_coord(w / 2, workspace.width - w / 2, snap))
    cy = draw(_coord(h / 2, workspace.height - h / 2, snap))
    return Module(id=ident, size=(w, h), cable=draw(edges), at=(cx + tool[0], cy + tool[1]), tool=tool)


def _coord(lo: float, hi: float, snap: bool):
    inner = st.floats(lo, hi, allow_nan=False, allow_infinity=False)
    if not snap:
        return inner
    return st.one_of(st.just(lo), st.just(hi), inner, st.integers(int(lo) + 1, max(int(lo) + 1, int(hi))).map(float).filter(lambda v: lo <= v <= hi))


def reals(lo: float, hi: float):
    """Numbers in [lo, hi] as scenarios have them: whole, one decimal, many
    decimals, and the ends of the range."""
    raw = st.floats(lo, hi, allow_nan=False, allow_infinity=False)
    return st.one_of(raw, raw.map(lambda x: min(max(round(x, 1), lo), hi)),
                     st.integers(math.ceil(lo), max(math.ceil(lo), math.floor(hi))).map(float)
                     .filter(lambda x: lo <= x <= hi),
                     st.sampled_from([lo, hi]))


class HypothesisSource:
    """tether.runtime.worlds.Source over Hypothesis draws, so a failing world shrinks."""

    def __init__(self, data) -> None:
        self.data = data

    def real(self, lo: float, hi: float) -> float:
        return self.data.draw(st.floats(lo, hi, allow_nan=False, allow_infinity=False)) if lo < hi else lo

    def integer(self, lo: int, hi: int) -> int:
        return self.data.draw(st.integers(lo, hi))

    def choice(self, options):
        return self.data.draw(st.sampled_from(list(options)))

    def chance(self, p: float) -> bool:
        return self.data.draw(st.integers(0, 999)) < p * 1000
