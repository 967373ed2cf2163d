"""Scenario generators for the benchmarks: tethered cells at constant density.

Tethered modules cannot fill an area: every shadow reaches an edge, so at
most (edge length / module width) modules line up along one edge. Constant
density therefore means a constant number of modules per unit of
*perimeter*: the cell's side grows linearly with n. Modules are spread
round the four edges at random gaps and depths; a share of them is moving
(a two-segment rest of path along and across their cable).
"""

from __future__ import annotations

import random

SIZE = 100.0      # module footprint side (mm)
PITCH = 260.0     # perimeter per module along an edge (mm)
DEPTH = 320.0     # modules stay within this distance of their edge; corners stay empty
PROFILE = [[2000, 400], [1000, 800]]


def cell(n: int, seed: int = 0, moving_share: float = 0.4) -> dict:
    """A scenario dict with n modules spread round the four edges."""
    rng = random.Random(seed)
    per_edge = [n // 4 + (1 if k < n % 4 else 0) for k in range(4)]
    side = 2 * DEPTH + (max(per_edge) + 1) * PITCH
    modules = []
    edges = ["south", "north", "west", "east"]
    for k, edge in enumerate(edges):
        count = per_edge[k]
        for i in range(count):
            along = DEPTH + PITCH * (i + 1) + rng.uniform(-40, 40)
            depth = rng.uniform(SIZE, DEPTH - SIZE)  # how far from its own edge
            at = _place(edge, along, depth, side)
            m = {"id": f"m{len(modules) + 1}", "size": [SIZE, SIZE], "cable": edge, "at": at}
            if rng.random() < moving_share:
                d2 = min(DEPTH - SIZE / 2, depth + rng.uniform(-60, 80))
                mid = _place(edge, along, max(SIZE, d2), side)
                end = _place(edge, along + rng.uniform(-30, 30), max(SIZE, d2), side)
                m["path"] = [at, mid, end]
                if mid == at:
                    m["path"] = [at, end]
            modules.append(m)
    return {"workspace": {"width": side, "height": side, "clearance": 2.0},
            "modules": modules, "profile": PROFILE, "requests": []}


def _place(edge: str, along: float, depth: float, side: float) -> list[float]:
    if edge == "south":
        return [along, depth]
    if edge == "north":
        return [side - along, side - depth]
    if edge == "west":
        return [depth, side - along]
    return [side - depth, along]


def with_plan_request(doc: dict, seed: int) -> dict:
    """The same cell with one request: a standing module to a random free-looking place."""
    rng = random.Random(seed)
    standing = [m for m in doc["modules"] if "path" not in m] or doc["modules"][:1]
    m = rng.choice(standing)
    m.pop("path", None)
    side = doc["workspace"]["width"]
    x, y = m["at"]
    shift = rng.uniform(-0.4, 0.4) * PITCH
    reach = rng.uniform(60, side - 60)  # along the own cable: into the middle, or far across
    if m["cable"] in ("south", "north"):
        to = [min(side - 60, max(60, x + shift)), reach]
    else:
        to = [reach, min(side - 60, max(60, y + shift))]
    out = dict(doc)
    out["requests"] = [{"process": "bench", "module": m["id"], "to": to}]
    return out
