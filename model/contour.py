"""Obstacle contours: the free space of a planning module as a hypograph (§4.2).

Theory of operation. Work in the planning module's virtual frame (its cable
at the bottom) and track its footprint *centre*. An obstacle's shadow there
is a box ``[a, b] x [c, d]`` anchored to some edge; the planning module's own
shadow reaches down to ``v = 0``, so with half extents ``hw, hh`` (clearance
included) the two collide iff ``a - hw < x < b + hw`` and ``y > c - hh``.
Every obstacle therefore forbids an *epigraph*, and the free space is the
region below one function: the lower envelope of the workspace ceiling and a
"notch" per obstacle. A standing obstacle gives a flat notch on an open
interval; an obstacle sweeping a straight segment gives the union of its
boxes along the way, whose bounds are linear in time, hence the hull of the
end boxes, hence at most three pieces: a flat one and one slope on each side
that moves (see :func:`sweep_pieces`).

A :class:`Contour` is that function over the domain ``[lo, hi]``:
breakpoints ``xs``, the value at every breakpoint ``pv``, and on every open
piece between breakpoints a line given by its one-sided limits ``yl``,
``yr``, plus the obstacle that produces it. Values at breakpoints are kept
separately because notches are open: where two notches only touch, the
point between them is free (touching is allowed), a needle of free space.

Building: flat notches by one sort and a heap sweep; sloped functions by
pairwise linear-time merges (the paper's bridge points, §4.2.4) in a
balanced tree; all in O(n log n). :func:`envelope_incremental` is the
paper's one-at-a-time O(n^2) build, kept as the benchmark's baseline.

Queries are exact at breakpoints (no sampling): a straight segment is free
iff it is below the contour at every breakpoint it spans and at both ends
of every piece it crosses, because both are linear in between.
"""

from __future__ import annotations

import heapq
from bisect import bisect_left, bisect_right
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from tether.model.errors import InternalError
from tether.model.tolerance import LENGTH  # overlaps this thin count as touching (the one rule)

Piece = tuple[float, float, float, float]  # (x0, x1, y at x0+, y at x1-) on the open interval


@dataclass(frozen=True, slots=True)
class Contour:
    """A piecewise-linear function on ``[xs[0], xs[-1]]``, explicitly represented."""

    xs: tuple[float, ...]           # breakpoints, strictly increasing
    pv: tuple[float, ...]           # value at each breakpoint
    yl: tuple[float, ...]           # piece i on (xs[i], xs[i+1]): limit at its left end
    yr: tuple[float, ...]           # ... and at its right end
    src: tuple[str | None, ...]     # obstacle producing piece i (None: workspace ceiling)

    @staticmethod
    def flat(lo: float, hi: float, value: float, src: str | None = None) -> Contour:
        return Contour((lo, hi), (value, value), (value,), (value,), (src,))

    @property
    def lo(self) -> float:
        return self.xs[0]

    @property
    def hi(self) -> float:
        return self.xs[-1]

    def __len__(self) -> int:
        return len(self.yl)

    # --- evaluation -------------------------------------------------------

    def _on_piece(self, i: int, x: float) -> float:
        x0, x1 = self.xs[i], self.xs[i + 1]
        y0, y1 = self.yl[i], self.yr[i]
        if y0 == y1:
            return y0
        return y0 + (y1 - y0) * (x - x0) / (x1 - x0)

    def value_at(self, x: float) -> float:
        """f(x): the highest free centre y at x (the point value at breakpoints)."""
        xs = self.xs
        i = bisect_left(xs, x)
        if i < len(xs) and xs[i] == x:
            return self.pv[i]
        if i == 0 or i == len(xs):
            raise InternalError(f"x = {x} is outside the contour's domain [{xs[0]}, {xs[-1]}]")
        return self._on_piece(i - 1, x)

    def minimum(self, x0: float, x1: float) -> float:
        """The infimum of f over the closed interval between x0 and x1."""
        if x0 > x1:
            x0, x1 = x1, x0
        best = min(self.value_at(x0), self.value_at(x1))
        xs, pv = self.xs, self.pv
        i0 = bisect_right(xs, x0)          # first breakpoint > x0
        i1 = bisect_left(xs, x1)           # first breakpoint >= x1
        for j in range(i0, i1):
            if pv[j] < best:
                best = pv[j]
        # Pieces crossed: limits at their (clipped) ends.
        for p in range(max(i0 - 1, 0), min(i1, len(self.yl))):
            u, v = max(xs[p], x0), min(xs[p + 1], x1)
            if u < v:
                best = min(best, self._on_piece(p, u), self._on_piece(p, v))
        return best

    def minimum_from(self, x0: float) -> RunningMinimum:
        """x1 -> minimum(x0, x1), each in O(log n) after O(n log n) once (see
        :class:`RunningMinimum`)."""
        return RunningMinimum(self, x0)

    def segment_free(self, p: tuple[float, float], q: tuple[float, float]) -> bool:
        """True when the straight motion of the centre from p to q stays under f."""
        (px, py), (qx, qy) = p, q
        if px == qx:
            return max(py, qy) <= self.value_at(px) + LENGTH
        if px > qx:
            (px, py), (qx, qy) = (qx, qy), (px, py)
        slope = (qy - py) / (qx - px)
        xs, pv = self.xs, self.pv
        if py > self.value_at(px) + LENGTH or qy > self.value_at(qx) + LENGTH:
            return False
        i0 = bisect_right(xs, px)
        i1 = bisect_left(xs, qx)
        for j in range(i0, i1):
            if py + slope * (xs[j] - px) > pv[j] + LENGTH:
                return False
        for k in range(max(i0 - 1, 0), min(i1, len(self.yl))):
            u, v = max(xs[k], px), min(xs[k + 1], qx)
            if u < v and (py + slope * (u - px) > self._on_piece(k, u) + LENGTH
                          or py + slope * (v - px) > self._on_piece(k, v) + LENGTH):
                return False
        return True

    def path_free(self, points: Sequence[tuple[float, float]]) -> bool:
        if len(points) == 1:
            return points[0][1] <= self.value_at(points[0][0]) + LENGTH
        return all(self.segment_free(points[i], points[i + 1]) for i in range(len(points) - 1))


class RunningMinimum:
    """The minimum of a contour from x0 to any x1: the minima from x0 to
    every breakpoint on either side, accumulated once; a call costs O(log n)."""

    __slots__ = ("f", "x0", "lo_j", "hi_j", "right", "left")

    def __init__(self, f: Contour, x0: float) -> None:
        xs = f.xs
        self.f, self.x0 = f, x0
        self.lo_j, self.hi_j = bisect_right(xs, x0) - 1, bisect_left(xs, x0)
        self.right: list[float] = []     # right[k]: minimum(x0, xs[hi_j + k])
        acc, prev = float("inf"), x0
        for j in range(self.hi_j, len(xs)):
            acc, prev = min(acc, f.minimum(prev, xs[j])), xs[j]
            self.right.append(acc)
        self.left: list[float] = []      # left[k]: minimum(xs[lo_j - k], x0)
        acc, prev = float("inf"), x0
        for j in range(self.lo_j, -1, -1):
            acc, prev = min(acc, f.minimum(xs[j], prev)), xs[j]
            self.left.append(acc)

    def __call__(self, x1: float) -> float:
        f, x0, xs = self.f, self.x0, self.f.xs
        if x1 >= x0:
            k = bisect_right(xs, x1) - 1          # last breakpoint <= x1
            return f.minimum(x0, x1) if k < self.hi_j else min(self.right[k - self.hi_j], f.minimum(xs[k], x1))
        k = bisect_left(xs, x1)                   # first breakpoint >= x1
        return f.minimum(x1, x0) if k > self.lo_j else min(self.left[self.lo_j - k], f.minimum(x1, xs[k]))

    def reach(self, floor: float) -> tuple[float, float]:
        """The breakpoints nearest x0 on either side past which the minimum
        from x0 is below ``floor`` (the domain's ends if it never is): for
        every x1 outside them, minimum(x0, x1) < floor."""
        xs = self.f.xs
        hi = next((xs[self.hi_j + k] for k, m in enumerate(self.right) if m < floor), xs[-1])
        lo = next((xs[self.lo_j - k] for k, m in enumerate(self.left) if m < floor), xs[0])
        return lo, hi


# --- building ---------------------------------------------------------------

class _Builder:
    """Accumulates pieces left to right, fusing collinear neighbours of one source."""

    __slots__ = ("xs", "pv", "yl", "yr", "src")

    def __init__(self, x: float, value: float) -> None:
        self.xs = [x]
        self.pv = [value]
        self.yl: list[float] = []
        self.yr: list[float] = []
        self.src: list[str | None] = []

    def piece(self, x1: float, y0: float, y1: float, s: str | None, p1: float) -> None:
        """Append the piece (xs[-1], x1) with limits y0, y1, and the point value p1 at x1."""
        xs = self.xs
        x0 = xs[-1]
        if x1 <= x0:
            return
        if self.src and self.src[-1] == s and self.yr[-1] == y0 == self.pv[-1]:
            px = xs[-2]
            pl = self.yl[-1]
            # Collinear continuation of the previous piece: drop the joint.
            if (pl == y0 and y0 == y1) or abs(pl + (y1 - pl) * (x0 - px) / (x1 - px) - y0) <= 1e-12 * (1.0 + abs(y0)):
                xs[-1] = x1
                self.yr[-1] = y1
                self.pv[-1] = p1
                return
        xs.append(x1)
        self.pv.append(p1)
        self.yl.append(y0)
        self.yr.append(y1)
        self.src.append(s)

    def done(self) -> Contour:
        return Contour(tuple(self.xs), tuple(self.pv), tuple(self.yl), tuple(self.yr), tuple(self.src))


def merge(f: Contour, g: Contour) -> Contour:
    """The pointwise minimum of two contours on the same domain, in one linear pass."""
    if f.xs[0] != g.xs[0] or f.xs[-1] != g.xs[-1]:
        raise InternalError("contours to merge must share their domain")
    fx, gx = f.xs, g.xs
    out = _Builder(fx[0], min(f.pv[0], g.pv[0]))
    i = j = 0
    x = fx[0]
    hi = fx[-1]
    while True:
        nf, ng = fx[i + 1], gx[j + 1]
        nx = nf if nf < ng else ng
        fu, fv = f._on_piece(i, x), f._on_piece(i, nx)
        gu, gv = g._on_piece(j, x), g._on_piece(j, nx)
        pf = f.pv[i + 1] if nf == nx else fv
        pg = g.pv[j + 1] if ng == nx else gv
        point = pf if pf < pg else pg
        d0, d1 = fu - gu, fv - gv
        if d0 <= 0.0 and d1 <= 0.0:
            out.piece(nx, fu, fv, f.src[i], point)
        elif d0 >= 0.0 and d1 >= 0.0:
            out.piece(nx, gu, gv, g.src[j], point)
        else:
            t = d0 / (d0 - d1)
            xc = x + t * (nx - x)
            if x < xc < nx:
                yc = fu + t * (fv - fu)
                if d0 < 0.0:  # f is lower first, then g
                    out.piece(xc, fu, yc, f.src[i], yc)
                    out.piece(nx, yc, gv, g.src[j], point)
                else:
                    out.piece(xc, gu, yc, g.src[j], yc)
                    out.piece(nx, yc, fv, f.src[i], point)
            else:
                # Rounding put the crossing on an end: the lower at the midpoint wins.
                if fu + fv <= gu + gv:
                    out.piece(nx, fu, fv, f.src[i], point)
                else:
                    out.piece(nx, gu, gv, g.src[j], point)
        if nx >= hi:
            break
        if nf == nx:
            i += 1
        if ng == nx:
            j += 1
        x = nx
    return out.done()


def from_pieces(lo: float, hi: float, ceiling: float, pieces: Sequence[Piece], src: str | None) -> Contour:
    """One obstacle's function: contiguous open pieces, the ceiling elsewhere.

    ``pieces`` are left to right and continuous at their joints; the ends of
    the run are open (the obstacle does not reach them), so the point values
    there are the ceiling. Parts outside ``[lo, hi]`` are cut off.
    """
    out = _Builder(lo, ceiling)
    for x0, x1, y0, y1 in pieces:
        if x1 <= lo or x0 >= hi:
            continue
        if x0 < lo:
            y0 = y0 + (y1 - y0) * (lo - x0) / (x1 - x0)
            x0 = lo
        if x1 > hi:
            y1 = y0 + (y1 - y0) * (hi - x0) / (x1 - x0)
            x1 = hi
        if x0 > out.xs[-1]:
            out.piece(x0, ceiling, ceiling, None, ceiling)
        elif out.yl:  # a joint between two pieces of the run: continuous
            out.pv[-1] = y0
        out.piece(x1, y0, y1, src, ceiling)
    if out.xs[-1] < hi:
        out.piece(hi, ceiling, ceiling, None, ceiling)
    return out.done()


def flat_envelope(lo: float, hi: float, ceiling: float,
                  notches: Iterable[tuple[float, float, float, str]]) -> Contour:
    """Lower envelope of flat notches ``(x0, x1, value, src)`` on open intervals.

    One sort of the interval ends and a heap of the active notches: at each
    event the point value is the lowest notch strictly containing it, the
    piece after it the lowest active one. O(n log n).
    """
    starts = sorted(n for n in notches if n[0] < hi and n[1] > lo and n[0] < n[1])
    active: list[tuple[float, float, str]] = []   # (value, end, src)
    out = _Builder(lo, ceiling)
    k, n = 0, len(starts)
    while k < n and starts[k][0] < lo:  # covers lo itself: active before its point
        heapq.heappush(active, (starts[k][2], starts[k][1], starts[k][3]))
        k += 1
    x = lo
    while True:
        while active and active[0][1] <= x:
            heapq.heappop(active)
        out.pv[-1] = active[0][0] if active and active[0][0] < ceiling else ceiling
        while k < n and starts[k][0] <= x:
            a, b, v, s = starts[k]
            heapq.heappush(active, (v, b, s))
            k += 1
        while active and active[0][1] <= x:
            heapq.heappop(active)
        if x >= hi:
            break
        nxt = min(starts[k][0], hi) if k < n else hi
        if active:
            # Next event: a start, or the end of the lowest active notch (the
            # only end that can change the minimum before something else does).
            nxt = min(nxt, active[0][1])
        value, s = (active[0][0], active[0][2]) if active and active[0][0] < ceiling else (ceiling, None)
        out.piece(nxt, value, value, s, value)
        x = nxt
    return out.done()


def envelope(contours: Sequence[Contour]) -> Contour:
    """Pointwise minimum of many contours by a balanced tree of linear merges."""
    layer = list(contours)
    if not layer:
        raise InternalError("envelope of no contours")
    while len(layer) > 1:
        nxt = [merge(layer[i], layer[i + 1]) for i in range(0, len(layer) - 1, 2)]
        if len(layer) % 2:
            nxt.append(layer[-1])
        layer = nxt
    return layer[0]


def envelope_incremental(contours: Sequence[Contour]) -> Contour:
    """The paper's build (§4.2.4, §6): merge obstacles one at a time, O(n^2)."""
    result = contours[0]
    for c in contours[1:]:
        result = merge(result, c)
    return result


# --- obstacles in C-space ---------------------------------------------------

def notch(box: tuple[float, float, float, float], hw: float, hh: float) -> tuple[float, float, float]:
    """A standing obstacle box (a, b, c, d) -> its open notch (lo, hi, value)."""
    a, b, c, _ = box
    return (a - hw, b + hw, c - hh)


def sweep_pieces(box0: tuple[float, float, float, float], box1: tuple[float, float, float, float],
                 hw: float, hh: float) -> list[Piece]:
    """The notch function of an obstacle whose box moves linearly from box0 to box1.

    With ``A_t = a_t - hw``, ``B_t = b_t + hw``, ``C_t = c_t - hh`` all linear
    in t, the forbidden region is ``{(x, y): exists t, A_t < x < B_t, y > C_t}``.
    For fixed x the feasible t form an interval and C_t is monotone, so the
    bound is C at the end of that interval nearest the lower end: flat on
    the lower end's interval, and a slope toward the other end's C on each
    side where the interval moves outward.
    """
    A0, B0, C0 = box0[0] - hw, box0[1] + hw, box0[2] - hh
    A1, B1, C1 = box1[0] - hw, box1[1] + hw, box1[2] - hh
    if C1 < C0:  # make end 0 the lower one
        A0, B0, C0, A1, B1, C1 = A1, B1, C1, A0, B0, C0
    pieces: list[Piece] = []
    if C0 == C1:
        return [(min(A0, A1), max(B0, B1), C0, C0)]
    if A1 < A0:
        pieces.append((A1, A0, C1, C0))
    pieces.append((A0, B0, C0, C0))
    if B1 > B0:
        pieces.append((B0, B1, C0, C1))
    return pieces
