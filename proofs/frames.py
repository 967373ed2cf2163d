"""Lemma 2, virtual frames (§4.1; model/frames.py).

The matrices are read from ``tether.model.frames._MATRIX`` and the edge
table from ``_EDGE_IN_FRAME``, so the proof is about the code's frames, not a
copy. The offset rule (``Frame.of``: ``tu = -min(0, a W) - min(0, b H)``,
likewise ``tv``; ``W', H'`` swapped for quarter turns) is restated here over
a backend and tests/test_proofs.py checks it against ``Frame.of``.

For each of the four frames, with symbolic W, H > 0: an isometry, a proper
rotation (det = +1), its own cable edge goes to v = 0, the workspace goes
onto [0, W'] x [0, H'], to_world undoes to_virtual (and back), every world
edge lands on the virtual edge the table names, and a footprint box of half
sizes (hx, hy) centred at p lands on the box centred at to_virtual(p) with
the half sizes size_to_virtual gives (what cspace.virtual_box relies on).
"""

from __future__ import annotations

import sys
from pathlib import Path

if __package__ in (None, ""):  # pragma: no cover - run as a script
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import z3

from proofs.common import PY, Z3, Check, main
from tether.model.frames import _EDGE_IN_FRAME, _MATRIX
from tether.model.world import Edge

MATRIX = _MATRIX
EDGE_IN_FRAME = _EDGE_IN_FRAME


def frame_formula(m, W, H, B=PY):
    """(a, b, c, d, tu, tv, W', H') as Frame.of builds them from matrix m."""
    a, b, c, d = m
    tu = -B.min(0.0, a * W) - B.min(0.0, b * H)
    tv = -B.min(0.0, c * W) - B.min(0.0, d * H)
    vw, vh = (W, H) if b == 0 else (H, W)
    return (a, b, c, d, tu, tv, vw, vh)


def to_virtual(f, p):
    a, b, c, d, tu, tv = f[:6]
    x, y = p
    return (a * x + b * y + tu, c * x + d * y + tv)


def to_world(f, q):
    """Frame.to_world: subtract the offset, apply the transpose."""
    a, b, c, d, tu, tv = f[:6]
    u, v = q[0] - tu, q[1] - tv
    return (a * u + c * v, b * u + d * v)


def to_world_untransposed(f, q):
    """Wrong twin: the matrix itself instead of its transpose."""
    a, b, c, d, tu, tv = f[:6]
    u, v = q[0] - tu, q[1] - tv
    return (a * u + b * v, c * u + d * v)


def size_to_virtual(f, size):
    return size if f[1] == 0 else (size[1], size[0])


def _on_edge(e: Edge, p, W, H):
    x, y = p
    inside_x, inside_y = z3.And(0 <= x, x <= W), z3.And(0 <= y, y <= H)
    return {Edge.SOUTH: z3.And(y == 0, inside_x), Edge.NORTH: z3.And(y == H, inside_x),
            Edge.WEST: z3.And(x == 0, inside_y), Edge.EAST: z3.And(x == W, inside_y)}[e]


def _in_box(p, lo, hi):
    return z3.And(lo[0] <= p[0], p[0] <= hi[0], lo[1] <= p[1], p[1] <= hi[1])


def _claims(matrix, W, H, inverse=to_world, sizer=size_to_virtual, edges=EDGE_IN_FRAME):
    """Per property, the conjunction over the four frames."""
    x1, y1, x2, y2, u, v, hx, hy = z3.Reals("x1 y1 x2 y2 u v hx hy")
    p, q = (x1, y1), (x2, y2)
    out: dict[str, list] = {k: [] for k in
                            ("isometry", "determinant", "cable_edge", "onto", "inverse", "edge_images", "boxes")}
    for e in Edge:
        f = frame_formula(matrix[e], W, H, Z3)
        a, b, c, d = matrix[e]
        vw, vh = f[6], f[7]
        (u1, v1), (u2, v2) = to_virtual(f, p), to_virtual(f, q)
        out["isometry"].append((u1 - u2) ** 2 + (v1 - v2) ** 2 == (x1 - x2) ** 2 + (y1 - y2) ** 2)
        out["determinant"].append(z3.IntVal(a * d - b * c) == 1)
        out["cable_edge"].append(z3.Implies(_on_edge(e, p, W, H), v1 == 0))
        inside = _in_box(p, (0, 0), (W, H))
        vin = _in_box((u, v), (0, 0), (vw, vh))
        back = inverse(f, (u, v))
        out["onto"].append(z3.And(z3.Implies(inside, _in_box((u1, v1), (0, 0), (vw, vh))),
                                  z3.Implies(vin, _in_box(back, (0, 0), (W, H)))))
        rx, ry = inverse(f, (u1, v1))
        fu, fv = to_virtual(f, back)
        out["inverse"].append(z3.And(rx == x1, ry == y1, fu == u, fv == v))
        for g in Edge:
            out["edge_images"].append(z3.Implies(_on_edge(g, p, W, H), _on_edge(edges[e][g], (u1, v1), vw, vh)))
        # A footprint box centred at q with half sizes (hx, hy), and its claimed image.
        hu, hv = sizer(f, (hx, hy))
        in_world = _in_box(p, (x2 - hx, y2 - hy), (x2 + hx, y2 + hy))
        in_virtual = _in_box((u1, v1), (u2 - hu, v2 - hv), (u2 + hu, v2 + hv))
        out["boxes"].append(z3.Implies(z3.And(hx >= 0, hy >= 0), in_world == in_virtual))
    return {k: z3.And(*v) for k, v in out.items()}


def checks() -> list[Check]:
    W, H = z3.Reals("W H")
    ws = [W > 0, H > 0]
    good = _claims(MATRIX, W, H)
    lemmas = [Check(f"frames.{k}", ws, claim, note="all four frames") for k, claim in good.items()]

    # Wrong twins: a reflection for EAST (det -1), a shear (not an isometry), no
    # offsets (the workspace lands off [0, W'] x [0, H']), the inverse without the
    # transpose, the size not swapped by quarter turns, the SOUTH frame's bottom
    # claimed for a NORTH cable, the edge table of the inverse rotation.
    reflect = dict(MATRIX, **{Edge.EAST: (0, 1, 1, 0)})
    shear = dict(MATRIX, **{Edge.SOUTH: (1, 1, 0, 1)})
    swapped_edges = {e: {g: MATRIX_T_EDGES[e][g] for g in Edge} for e in Edge}
    twins = [
        Check("frames.twin_reflection", ws, _claims(reflect, W, H)["determinant"], twin_of="frames.determinant"),
        Check("frames.twin_shear", ws, _claims(shear, W, H)["isometry"], twin_of="frames.isometry"),
        Check("frames.twin_no_offset", ws, _no_offset_onto(W, H), twin_of="frames.onto"),
        Check("frames.twin_untransposed_inverse", ws, _claims(MATRIX, W, H, inverse=to_world_untransposed)["inverse"],
              twin_of="frames.inverse"),
        Check("frames.twin_unswapped_size", ws, _claims(MATRIX, W, H, sizer=lambda f, s: s)["boxes"],
              twin_of="frames.boxes"),
        Check("frames.twin_wrong_cable_edge", ws, _wrong_edge(W, H), twin_of="frames.cable_edge"),
        Check("frames.twin_inverse_edge_table", ws, _claims(MATRIX, W, H, edges=swapped_edges)["edge_images"],
              twin_of="frames.edge_images"),
    ]
    return lemmas + twins


def _transposed_edge_table():
    normal = {Edge.SOUTH: (0, -1), Edge.NORTH: (0, 1), Edge.EAST: (1, 0), Edge.WEST: (-1, 0)}
    by_normal = {v: k for k, v in normal.items()}
    return {fe: {e: by_normal[(a * nx + c * ny, b * nx + d * ny)] for e, (nx, ny) in normal.items()}
            for fe, (a, b, c, d) in MATRIX.items()}


MATRIX_T_EDGES = _transposed_edge_table()


def _no_offset_onto(W, H):
    x, y = z3.Reals("x y")
    parts = []
    for e in Edge:
        f = frame_formula(MATRIX[e], W, H, Z3)
        f0 = f[:4] + (0, 0) + f[6:]
        u, v = to_virtual(f0, (x, y))
        parts.append(z3.Implies(_in_box((x, y), (0, 0), (W, H)), _in_box((u, v), (0, 0), (f[6], f[7]))))
    return z3.And(*parts)


def _wrong_edge(W, H):
    x, y = z3.Reals("x y")
    f = frame_formula(MATRIX[Edge.SOUTH], W, H, Z3)
    return z3.Implies(_on_edge(Edge.NORTH, (x, y), W, H), to_virtual(f, (x, y))[1] == 0)


if __name__ == "__main__":
    sys.exit(main(checks))
