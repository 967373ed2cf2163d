"""Random small worlds with one blocked request each, sorted by the displacement oracle's class (issue 15).

Each instance is a §8 scenario (docs/design.md) that ``tether schedule``
reads as it is: a 600-900 x 450-700 mm workspace, clearance 2 mm, 4 to 7
modules of 80-160 mm a side with cables on random edges, real-valued
coordinates and tool offsets, no module moving, and one request from
process p1 whose module has *no* path in the world as it stands (the
oracle's P*, and so every path of the family, hits some module). The
oracle (:mod:`tether.verify.oracle`) classifies it as "one", "two" or
"cascade"; unsolved ones are counted, not kept.

Worlds are built module by module on free places (a place is drawn, kept
when its shadow is clear of those placed, redrawn otherwise), never drawn
whole and thrown away. Modules are drawn near their cable edge more often
than far from it, as parked modules stand. Pure random worlds give few
cascades, so every other world is *biased*: a chain along one edge, the
request's goal reaching into the opposite edge's row where a module
stands, and a neighbour beside that one, which the neighbour must leave
before it can move (a helper not in the request's way). The oracle
decides every class either way.

Deterministic: everything comes from one ``random.Random(seed)`` and the
oracle's search, which depends on no time and no hash order.

    python -m tether.verify.instances --seed 1 --per-class 40 > instances.jsonl

writes one scenario per line (``name`` "<class>-<k>", ``description`` the
oracle's answer), in class order; the counts go to standard error.
"""

from __future__ import annotations

import argparse
import json
import random
import sys

from tether.verify import oracle

CLASSES = ("one", "two", "cascade")
EDGES = ("south", "north", "east", "west")
CLEARANCE = 2.0
PROFILE = [[2000.0, 400.0], [1000.0, 800.0]]


def _extent(doc: dict, cable: str) -> tuple[float, float]:
    """(length of the cable edge, depth across it) of the workspace."""
    ws = doc["workspace"]
    return (ws["width"], ws["height"]) if cable in ("south", "north") else (ws["height"], ws["width"])


def _at(doc: dict, cable: str, size: tuple[float, float], tool: tuple[float, float], u: float, depth: float):
    """The point of interest for a footprint whose centre is u along the
    cable edge and whose near side is depth away from it."""
    w, h = size
    W, H = doc["workspace"]["width"], doc["workspace"]["height"]
    if cable == "south":
        cx, cy = u, depth + h / 2.0
    elif cable == "north":
        cx, cy = u, H - depth - h / 2.0
    elif cable == "west":
        cx, cy = depth + w / 2.0, u
    else:
        cx, cy = W - depth - w / 2.0, u
    return [cx + tool[0], cy + tool[1]]


def _span(cable: str, size: tuple[float, float]) -> tuple[float, float]:
    """(footprint along the cable edge, across it)."""
    return size if cable in ("south", "north") else (size[1], size[0])


def _fits(doc: dict, mods: list[dict], new: dict) -> bool:
    world = oracle.World(doc["workspace"]["width"], doc["workspace"]["height"], CLEARANCE, ())
    m = _mod(new)
    if not oracle.fits(world, m, m.at):
        return False
    sh = oracle.shadow(world, m, m.at)
    return all(not oracle.boxes_collide(sh, oracle.shadow(world, o, o.at)) for o in map(_mod, mods))


def _mod(d: dict) -> oracle.Mod:
    return oracle.Mod(d["id"], d["size"][0], d["size"][1], d["cable"], tuple(d["tool"]), tuple(d["at"]))


def _draw_module(rng: random.Random, doc: dict, mods: list[dict], mid: str, cable: str | None = None,
                 u: float | None = None, depth: float | None = None, tries: int = 60) -> dict | None:
    for _ in range(tries):
        c = cable or rng.choice(EDGES)
        size = (rng.uniform(80.0, 160.0), rng.uniform(80.0, 160.0))
        tool = (rng.uniform(-0.3, 0.3) * size[0], rng.uniform(-0.3, 0.3) * size[1])
        length, across = _extent(doc, c)
        along_w, across_h = _span(c, size)
        uu = u if u is not None else rng.uniform(along_w / 2.0, length - along_w / 2.0)
        if depth is not None:
            dd = depth
        elif rng.random() < 0.5:
            dd = 0.0
        else:
            dd = rng.uniform(0.0, max(0.0, 0.6 * across - across_h))
        new = {"id": mid, "size": list(size), "cable": c, "at": _at(doc, c, size, tool, uu, dd), "tool": list(tool)}
        if _fits(doc, mods, new):
            return new
    return None


def _workspace(rng: random.Random) -> dict:
    return {"workspace": {"width": rng.uniform(600.0, 900.0), "height": rng.uniform(450.0, 700.0),
                          "clearance": CLEARANCE},
            "modules": [], "profile": PROFILE}


def random_world(rng: random.Random) -> dict:
    doc = _workspace(rng)
    for i in range(rng.randint(4, 7)):
        m = _draw_module(rng, doc, doc["modules"], f"m{i + 1}")
        if m is not None:
            doc["modules"].append(m)
    return doc


def biased_world(rng: random.Random) -> dict:
    """A row on one edge (a blocker and its neighbour), the requester on the
    opposite edge, the rest random: the requester's goal reaches up into the
    row, so the blocker must slide along its edge, where the neighbour stands."""
    doc = _workspace(rng)
    row = rng.choice(EDGES)
    length, _ = _extent(doc, row)
    mods = doc["modules"]
    u = rng.uniform(0.15, 0.85) * length
    blocker = _draw_module(rng, doc, mods, "m1", cable=row, u=u, depth=0.0)
    if blocker is not None:
        mods.append(blocker)
        side = rng.choice((-1.0, 1.0))
        gap = rng.uniform(0.0, 40.0)
        wide = _span(row, blocker["size"])[0]
        for k, s in enumerate((side, -side)):
            if k == 1 and rng.random() < 0.5:
                break
            for _ in range(20):
                other = _draw_module(rng, doc, mods, f"m{len(mods) + 1}", cable=row, depth=0.0, tries=1,
                                     u=u + s * (wide / 2.0 + gap + rng.uniform(40.0, 80.0)))
                if other is not None:
                    mods.append(other)
                    break
    for i in range(len(mods), rng.randint(4, 7)):
        m = _draw_module(rng, doc, mods, f"m{len(mods) + 1}")
        if m is not None:
            mods.append(m)
    return doc


def random_request(rng: random.Random, doc: dict) -> dict:
    """A request for a random module to a random place where its footprint fits."""
    m = rng.choice(doc["modules"])
    c, size, tool = m["cable"], tuple(m["size"]), tuple(m["tool"])
    length, across = _extent(doc, c)
    along_w, across_h = _span(c, size)
    u = rng.uniform(along_w / 2.0, length - along_w / 2.0)
    d = rng.uniform(0.0, across - across_h) if rng.random() < 0.7 else 0.0
    return {"process": "p1", "module": m["id"], "to": _at(doc, c, size, tool, u, d), "id": "r1"}


def instances(seed: int, per_class: int, unsolved: int = 0,
              max_worlds: int | None = None) -> tuple[dict[str, list[dict]], dict]:
    """Per class, per_class scenarios (each with its one request), and the
    counts of what was drawn: worlds, requests tried, with a free path,
    and unsolved within the oracle's three moves. With ``unsolved``, also
    that many of the unsolved ones, under the key "unsolved" (drawn along
    the way: asking for them changes nothing else)."""
    rng = random.Random(seed)
    out: dict[str, list[dict]] = {k: [] for k in CLASSES}
    kept_unsolved: list[dict] = []
    counts = {"worlds": 0, "requests": 0, "static": 0, "unsolved": 0, **{k: 0 for k in CLASSES}}
    limit = max_worlds if max_worlds is not None else 400 * per_class + 1000
    while any(len(v) < per_class for v in out.values()) and counts["worlds"] < limit:
        counts["worlds"] += 1
        doc = biased_world(rng) if counts["worlds"] % 2 == 0 else random_world(rng)
        if len(doc["modules"]) < 4:
            continue
        taken = set()
        for _ in range(6):
            req = random_request(rng, doc)
            counts["requests"] += 1
            answer = oracle.solve(doc, req)
            kind = answer.kind
            if kind == "static":
                counts["static"] += 1
                continue
            if kind is None:
                counts["unsolved"] += 1
                if len(kept_unsolved) < unsolved and "unsolved" not in taken:
                    taken.add("unsolved")
                    kept_unsolved.append(_scenario(f"unsolved-{len(kept_unsolved):03d}", answer, doc, req))
                continue
            counts[kind] += 1
            if kind in taken or len(out[kind]) >= per_class:
                continue
            taken.add(kind)
            out[kind].append(_scenario(f"{kind}-{len(out[kind]):03d}", answer, doc, req))
    if unsolved:
        out["unsolved"] = kept_unsolved
    return out, counts


def _scenario(name: str, answer: oracle.Answer, doc: dict, req: dict) -> dict:
    return {"name": name, "description": describe(answer),
            "workspace": dict(doc["workspace"]), "modules": [dict(m) for m in doc["modules"]],
            "profile": doc["profile"], "requests": [req]}


def describe(answer: oracle.Answer) -> str:
    if answer.kind is None:
        return f"oracle: unsolved within three moves; in the way: {', '.join(answer.blockers)}; {answer.reason}"
    moves = " then ".join(m for m, _ in answer.moves[:-1]) or "nothing"
    detail = f" ({answer.detail})" if answer.detail else ""
    return (f"oracle: {answer.kind}{detail}; in the way: {', '.join(answer.blockers)}; "
            f"displaces {moves}, then {answer.moves[-1][0]} moves")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tether.verify.instances", description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--per-class", type=int, default=40)
    parser.add_argument("--unsolved", type=int, default=0, help="also write this many the oracle leaves unsolved")
    args = parser.parse_args(argv)
    found, counts = instances(args.seed, args.per_class, args.unsolved)
    for kind in found:
        for scenario in found[kind]:
            sys.stdout.write(json.dumps(scenario) + "\n")
    sys.stderr.write(" ".join(f"{k}={v}" for k, v in counts.items()) + "\n")
    return 0 if all(len(found[k]) >= args.per_class for k in CLASSES) else 1


if __name__ == "__main__":
    sys.exit(main())
