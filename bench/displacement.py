"""Displacement benchmark (issue 15): tether's scheduler against the exhaustive oracle.

The instances are tether.verify.instances' small worlds (fixed seed), each
a request whose module has no path until something is displaced, sorted
by the oracle (tether.verify.oracle) into one displacement, two
independent ones, and a cascade (a blocker that can move only after
another module has). Each runs through tether's own scheduler in process,
as ``tether schedule`` runs it (load_scenario, then
tether.runtime.schedule.simulate with the default settings): served means
the request's module completed a move at the destination and the request
is not among those the last Quiesce event leaves waiting. For every
instance tether serves, its displacement moves (Commits for the request
of another module) are compared with the oracle's minimum. The oracle's
time per instance is reported too.

    .venv/bin/python bench/displacement.py [--seed 1] [--per-class 40]

prints the table and writes it to bench/results/displacement.txt.
"""

from __future__ import annotations

import argparse
import collections
import os
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))   # the repository

from tether.model.scenario import load_scenario  # noqa: E402
from tether.runtime.schedule import simulate  # noqa: E402
from tether.runtime.soak import check  # noqa: E402
from tether.verify import oracle  # noqa: E402
from tether.verify.instances import CLASSES, instances  # noqa: E402

RESULTS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "results")


def run_tether(doc: dict) -> dict:
    """What tether does with the instance: served?, its displacement moves, the reason when not served."""
    req = doc["requests"][0]
    rid, module, goal = req["id"], req["module"], req["to"]
    t0 = time.perf_counter()
    events = [e.to_json() for e in simulate(load_scenario(doc)).events]
    spent = time.perf_counter() - t0
    chain = [(e["module"], e["path"]) for e in events if e["action"] == "Commit" and e["request"] == rid]
    arrived = any(e["action"] == "Complete" and e["module"] == module
                  and abs(e["at"][0] - goal[0]) <= 1e-6 and abs(e["at"][1] - goal[1]) <= 1e-6 for e in events)
    last = events[-1]
    waiting = {w["request"]: w["reason"] for w in last.get("waiting", [])} if last["action"] == "Quiesce" else {}
    rejected = [e["reason"] for e in events if e["action"] == "Reject" and e["request"] == rid]
    moves = [e["module"] for e in events if e["action"] == "Commit" and e["request"] == rid and e["module"] != module]
    served = arrived and rid not in waiting and not rejected
    why = waiting.get(rid) or (rejected[0] if rejected else "")
    outcome = check(doc)   # the soak's: the independent rectangle monitor, tether validate, the Quiesce
    unsafe = outcome.crash or outcome.collision or "; ".join(outcome.problems)
    return {"served": served, "displaced": moves, "why": why, "unsafe": unsafe, "unneeded": unneeded(doc, chain),
            "tether_s": spent}


def unneeded(doc: dict, chain: list[tuple[str, list]]) -> list[str]:
    """The displaced modules of a request's chain of moves that no other move
    of the chain needed out of the way: a module is needed when its shadow
    where it stood meets what another move of the chain sweeps (judged with
    the oracle's geometry, not the model's)."""
    world = oracle.read_world(doc)
    own = doc["requests"][0]["module"]
    out = []
    for mid, _ in chain:
        if mid == own:
            continue
        m = world.mod(mid)
        here = oracle.shadow(world, m, m.at)
        swept = [piece for other, path in chain if other != mid
                 for piece in oracle.path_pieces(world, world.mod(other), [tuple(p) for p in path])]
        if not any(oracle.collide(here, piece) for piece in swept):
            out.append(mid)
    return out


def bench(seed: int, per_class: int) -> tuple[list[str], list[dict]]:
    began = time.perf_counter()
    found, counts = instances(seed, per_class, unsolved=per_class)
    generate = time.perf_counter() - began
    rows = []
    for kind in CLASSES + ("unsolved",):
        for doc in found[kind]:
            t0 = time.perf_counter()
            answer = oracle.solve(doc)
            spent = time.perf_counter() - t0
            assert answer.kind == (None if kind == "unsolved" else kind), (doc["name"], answer.kind)
            got = run_tether(doc)
            rows.append({"name": doc["name"], "kind": kind, "detail": answer.detail, "oracle_s": spent,
                         "oracle_moves": answer.displacements, "reason": answer.reason,
                         "blockers": answer.blockers, **got})
    return report(seed, per_class, counts, generate, rows), rows


BEFORE = ("the search before issue 15 (commit f04579e; this bench, seed 1, 40 a class): one 39/40, two 37/40, "
          "cascade 28/40 (helper 21/30, ordered 7/10); 15 displacements above the oracle's minimum in the 104 served")


def report(seed: int, per_class: int, counts: dict, generate: float, rows: list[dict]) -> list[str]:
    lines = [f"command: .venv/bin/python bench/displacement.py --seed {seed} --per-class {per_class}",
             f"tether: {_revision()}",
             f"seed: {seed}   instances per class: {per_class}   (tether.verify.instances, tether.verify.oracle)",
             f"generation: {generate:.1f} s; drawn {counts['worlds']} worlds, {counts['requests']} requests: "
             f"{counts['static']} with a free path, {counts['one']} one, {counts['two']} two, "
             f"{counts['cascade']} cascade, {counts['unsolved']} unsolved by the oracle within three moves",
             "",
             "served: the request's module completes at the destination and the final Quiesce leaves the",
             "request waiting for nothing. moves: displacement moves tether committed for the request (served",
             "instances) against the oracle's minimum. safe: every instance's run (served or not) checked",
             "as make soak checks it: shadows never overlap (the rectangle monitor), the trace validates, it",
             "ends with a Quiesce that explains every waiting request. needed: every displaced module stood",
             "where another move of its request's chain sweeps (the oracle's geometry).",
             "",
             f"{'class':<9}{'served':>10}{'share':>8}{'=min':>6}{'+1':>5}{'+2..':>6}"
             f"{'mean moves':>12}{'oracle min':>12}{'oracle ms mean':>16}{'max':>8}{'tether ms mean':>16}"
             f"{'safe':>7}{'needed':>8}"]
    for kind in CLASSES + ("all",):
        rs = [r for r in rows if r["kind"] == kind or (kind == "all" and r["kind"] != "unsolved")]
        if not rs:
            continue
        served = [r for r in rs if r["served"]]
        extra = collections.Counter(min(len(r["displaced"]) - r["oracle_moves"], 2) for r in served)
        mean_moves = sum(len(r["displaced"]) for r in served) / len(served) if served else float("nan")
        mins = sum(r["oracle_moves"] for r in rs) / len(rs)
        ms = [1000 * r["oracle_s"] for r in rs]
        tms = [1000 * r["tether_s"] for r in rs]
        lines.append(f"{kind:<9}{len(served):>5}/{len(rs):<4}{len(served) / len(rs):>8.0%}{extra[0]:>6}{extra[1]:>5}"
                     f"{extra[2]:>6}{mean_moves:>12.2f}{mins:>12.2f}{sum(ms) / len(ms):>16.1f}{max(ms):>8.1f}"
                     f"{sum(tms) / len(tms):>16.1f}{sum(not r['unsafe'] for r in rs):>7}"
                     f"{sum(not r['unneeded'] for r in served):>8}")
        fewer = sum(n for k, n in extra.items() if k < 0)
        if fewer:
            lines[-1] += f"   (fewer than the oracle's minimum: {fewer})"
    casc = [r for r in rows if r["kind"] == "cascade"]
    for detail in ("helper", "ordered"):
        rs = [r for r in casc if r["detail"] == detail]
        if rs:
            lines.append(f"  cascade, {detail}: {sum(r['served'] for r in rs)}/{len(rs)} served")
    for r in rows:
        if r["unsafe"]:
            lines.append(f"  UNSAFE {r['name']}: {r['unsafe']}")
        if r["unneeded"]:
            lines.append(f"  UNNEEDED {r['name']}: displaced {', '.join(r['unneeded'])} for nothing")
    lines += ["", BEFORE]
    lines += ["", "not served (instance: tether's reason):"]
    for r in rows:
        if not r["served"] and r["kind"] != "unsolved":
            lines.append(f"  {r['name']}: {r['why']}")
    gone = [r for r in rows if r["kind"] == "unsolved"]
    if gone:
        ms = [1000 * r["oracle_s"] for r in gone]
        won = [r for r in gone if r["served"]]
        why = collections.Counter("three or more modules in the way" if "modules in the way" in r["reason"]
                                  else "no places within three moves" for r in gone)
        lines += ["", f"instances the oracle leaves unsolved within three moves: {len(gone)} "
                      f"(oracle ms mean {sum(ms) / len(ms):.1f}, max {max(ms):.1f}; "
                      + ", ".join(f"{n} {k}" for k, n in sorted(why.items())) + f"); tether serves {len(won)}:"]
        for r in won:
            lines.append(f"  {r['name']}: tether displaced {len(r['displaced'])} ({', '.join(r['displaced'])}); "
                         f"oracle: in the way {', '.join(r['blockers'])}: {r['reason']}")
    return lines


def _revision() -> str:
    """The commit the model and runtime came from, and whether they were changed since."""
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=here, capture_output=True,
                              text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "model", "runtime"], cwd=here,
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "not a git checkout"
    return f"commit {head}" + (" with uncommitted changes in model/ or runtime/" if dirty else "")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--per-class", type=int, default=40)
    parser.add_argument("--out", default=os.path.join(RESULTS, "displacement.txt"))
    args = parser.parse_args(argv)
    lines, _ = bench(args.seed, args.per_class)
    text = "\n".join(lines) + "\n"
    sys.stdout.write(text)
    if args.out:
        os.makedirs(os.path.dirname(args.out), exist_ok=True)
        with open(args.out, "w") as f:
            f.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
