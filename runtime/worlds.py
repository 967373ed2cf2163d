"""Random workcells as users and the hardware produce them: real coordinates.

The soak (``make soak``) and the property tests draw their scenarios here.
Numbers come in the forms a scenario meets in practice: whole millimetres,
one decimal, the many decimals of a measured or computed position, and the
extremes of their range. Modules are often placed *touching* another one,
exactly or within a hair (1e-12 to 1e-9 mm, either way), because that is
where tolerances break. Workspaces go up to a 10 m x 10 m platen; cables run
to all four edges; some modules are moving at time 0; requests mix legal and
illegal ones, every attribute, several processes and ownership.

The generator draws from a :class:`Source`, so one generator serves both a
seeded :class:`random.Random` (the soak, reproducible by seed) and
Hypothesis (the tests, which shrink a failure). A world is kept only if the
scenario loader accepts it (it refuses overlapping shadows at the start,
and moving modules whose path runs through another); what the loader
accepts, the checks downstream must then handle.
"""

from __future__ import annotations

import json
import random
from collections.abc import Sequence
from typing import Protocol, TypeVar

from tether.model.attributes import Attribute
from tether.model.errors import ScenarioError
from tether.model.scenario import load_scenario

T = TypeVar("T")

EDGES = ("south", "north", "east", "west")
PROFILES = ([[2000, 400], [1000, 800]], [[1500.5, 250.25]], [[3000, 300], [2000, 600], [800, 900]],
            [[800.125, 1200.75]])
HAIRS = (0.0, 0.0, 1e-12, -1e-12, 1e-9, -1e-9, 5e-10)
ATTRIBUTES = [a.value for a in Attribute]


class Source(Protocol):
    """Where the random choices come from."""

    def real(self, lo: float, hi: float) -> float: ...

    def integer(self, lo: int, hi: int) -> int: ...

    def choice(self, options: Sequence[T]) -> T: ...

    def chance(self, p: float) -> bool: ...


class RandomSource:
    """A :class:`Source` over a seeded :class:`random.Random`."""

    def __init__(self, seed: int) -> None:
        self.rng = random.Random(seed)

    def real(self, lo: float, hi: float) -> float:
        return self.rng.uniform(lo, hi)

    def integer(self, lo: int, hi: int) -> int:
        return self.rng.randint(lo, hi)

    def choice(self, options: Sequence[T]) -> T:
        return options[self.rng.randrange(len(options))]

    def chance(self, p: float) -> bool:
        return self.rng.random() < p


def number(src: Source, lo: float, hi: float) -> float:
    """A value in [lo, hi] in one of the forms a scenario meets."""
    form = src.integer(0, 5)
    x = src.real(lo, hi)
    if form == 0:
        x = float(round(x))
    elif form == 1:
        x = round(x, 1)
    elif form == 2:
        x = round(x, 3)
    elif form == 5:
        x = src.choice((lo, hi))
    return min(max(x, lo), hi)


def world(src: Source, modules: tuple[int, int] = (3, 8), requests: tuple[int, int] = (0, 12),
          big: float = 0.1) -> dict:
    """A scenario document the loader accepts."""
    if src.chance(big):
        width = height = 10000.0
    else:
        width, height = number(src, 300.0, 3000.0), number(src, 300.0, 3000.0)
    clearance = src.choice((0.0, 0.0, 2.0, 1e-9, number(src, 0.0, 5.0)))
    doc = {"workspace": {"width": width, "height": height, "clearance": clearance},
           "modules": [], "profile": src.choice(PROFILES) if src.chance(0.5) else _profile(src), "requests": []}
    wanted = src.integer(*modules)
    for _ in range(4 * wanted):
        if len(doc["modules"]) >= wanted:
            break
        _add_module(src, doc)
    if not doc["modules"]:
        doc["modules"].append({"id": "m1", "size": [10.0, 10.0], "cable": "south",
                               "at": [width / 2, height / 2]})
    for _ in range(src.integer(*requests)):
        doc["requests"].append(_request(src, doc))
    return doc


def _profile(src: Source) -> list[list[float]]:
    """1 to 3 stages of real numbers: 200 to 20000 mm/s^2, up to 2 m/s."""
    pairs, v = [], 0.0
    for _ in range(src.integer(1, 3)):
        v += number(src, 50.0, 700.0)
        pairs.append([number(src, 200.0, 20000.0), v])
    return pairs


def _accepted(doc: dict) -> bool:
    try:
        load_scenario(json.loads(json.dumps(doc)))
    except ScenarioError:
        return False
    return True


def _add_module(src: Source, doc: dict) -> None:
    ws = doc["workspace"]
    side = min(ws["width"], ws["height"])
    w, h = number(src, 20.0, side / 4), number(src, 20.0, side / 4)
    tool = [0.0, 0.0] if src.chance(0.6) else [number(src, -w / 2, w / 2), number(src, -h / 2, h / 2)]
    module = {"id": f"m{len(doc['modules']) + 1}", "size": [w, h], "cable": src.choice(EDGES), "tool": tool}
    for _ in range(6):
        at = _touching(src, doc, module) if doc["modules"] and src.chance(0.4) else _anywhere(src, doc, module)
        module["at"] = at
        module.pop("path", None)
        if src.chance(0.25):
            module["path"] = [at] + [_anywhere(src, doc, module) for _ in range(src.integer(1, 2))]
        doc["modules"].append(module)
        if _accepted(doc):
            return
        doc["modules"].pop()
        if "path" in module:   # standing there may still do
            del module["path"]
            doc["modules"].append(module)
            if _accepted(doc):
                return
            doc["modules"].pop()


def _anywhere(src: Source, doc: dict, module: dict) -> list[float]:
    ws = doc["workspace"]
    (w, h), (tx, ty) = module["size"], module["tool"]
    cx = number(src, w / 2, ws["width"] - w / 2)
    cy = number(src, h / 2, ws["height"] - h / 2)
    return [cx + tx, cy + ty]


def _touching(src: Source, doc: dict, module: dict) -> list[float]:
    """A place where the module's footprint (clearance included) touches
    another's, exactly or within a hair, on one of its four sides."""
    ws = doc["workspace"]
    cl = ws["clearance"]
    other = src.choice(doc["modules"])
    (ow, oh), (otx, oty) = other["size"], other["tool"]
    ox, oy = other["at"][0] - otx, other["at"][1] - oty
    (w, h), (tx, ty) = module["size"], module["tool"]
    hair = src.choice(HAIRS)
    gap_x = (ow + w) / 2 + 2 * cl + hair
    gap_y = (oh + h) / 2 + 2 * cl + hair
    side = src.integer(0, 3)
    if side < 2:
        cx = ox + (gap_x if side == 0 else -gap_x)
        cy = oy + src.choice((0.0, number(src, -oh, oh), (h - oh) / 2, (oh - h) / 2))
    else:
        cy = oy + (gap_y if side == 2 else -gap_y)
        cx = ox + src.choice((0.0, number(src, -ow, ow), (w - ow) / 2, (ow - w) / 2))
    return [cx + tx, cy + ty]


def _request(src: Source, doc: dict) -> dict:
    modules = doc["modules"]
    target = src.choice(modules)
    module_id = target["id"] if src.chance(0.95) else "nobody"
    kind = src.integer(0, 9)
    if kind == 0:                          # where another module is, or near it
        to = list(src.choice(modules)["at"])
    elif kind == 1:                        # where it already is
        to = list(target["at"])
    elif kind == 2:                        # beside another module
        to = _touching(src, doc, target)
    elif kind == 3:                        # outside, or at the very edge
        ws = doc["workspace"]
        to = [src.choice((-10.0, 0.0, ws["width"], ws["width"] + 5.5)), number(src, 0.0, ws["height"])]
    else:
        to = _anywhere(src, doc, target)
    attributes: list[str] = []
    if src.chance(0.5):
        for _ in range(src.integer(1, 2)):
            attributes.append(src.choice(ATTRIBUTES + ["notify", "notify", "bogus"] if src.chance(0.05)
                                         else ATTRIBUTES + ["notify", "notify"]))
    return {"process": src.choice(("p1", "p2", "p3")), "module": module_id, "to": to,
            "attributes": attributes}
