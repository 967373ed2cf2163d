"""Long runs: does a decision after 10^5 requests cost what it costs after 10?

Two measurements of the engine (tether.model.engine) driving the simulator
under a manual clock, as ``tether schedule`` does:

1. **Requests served.** The demo cell, fed without end: whenever a module's
   queue runs low, its process sends it another request, so the engine
   always has work. At checkpoints (10 to 10^5 requests served) the table
   gives the mean and 99th-percentile control cycle over the last stretch,
   the requests held in the engine's state and the process's peak memory
   (cycles of the last 1000 requests served before each checkpoint, so the
   stretches compare); once with Python's collector as it comes, once tuned
   as the daemon will tune it.
   Ratios are against the first checkpoint of the same run.
2. **One module's queue.** Q requests for one module, all sent at time 0,
   run to completion (``simulate``): time per request served, as a ratio to
   Q = 250 in the same process.

Wall-clock figures to read, never compared in a test.
"""

from __future__ import annotations

import gc
import json
import os
import random
import resource
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tether.model.engine import Engine  # noqa: E402
from tether.model.scenario import load_scenario  # noqa: E402
from tether.model.world import Request  # noqa: E402
from tether.runtime.clock import ManualClock  # noqa: E402
from tether.runtime.drivers.simulated import SimulatedController  # noqa: E402
from bench.demo import demo_scenario  # noqa: E402
from tether.runtime.schedule import simulate  # noqa: E402

RESULTS = ROOT / "bench" / "results"
CHECKPOINTS = (10, 100, 1_000, 10_000, 100_000)
WINDOW = 1_000   # requests served before each checkpoint whose cycles are timed


def peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def served(total: int, seed: int = 1, backlog: int = 3) -> list[str]:
    scenario = demo_scenario(requests=0, seed=seed, owning=False)
    rng = random.Random(seed)
    engine = Engine(scenario)
    clock = ManualClock()
    sim = SimulatedController({m.id: m.at for m in scenario.modules}, clock)
    homes = {m.id: m.at for m in scenario.modules}
    done = 0
    cycles: list[tuple[int, float]] = []   # (requests served before it, seconds)
    rows = []
    marks = iter(CHECKPOINTS)
    mark = next(marks)

    def feed(now: float) -> None:
        queued = {}
        for e in engine.requests.values():
            queued[e.module] = queued.get(e.module, 0) + 1
        for mid, (x, y) in homes.items():
            for _ in range(backlog - queued.get(mid, 0)):
                to = (x + rng.uniform(-120, 120), y + rng.uniform(-120, 120))
                engine.submit(Request(rng.choice(("p1", "p2", "p3")), mid, to), now)

    feed(0.0)
    while done < total:
        now = clock.now()
        for c in sim.poll_completed():
            done += sum(1 for e in engine.completed(c.module_id, c.at, c.t).retired)
        began = time.perf_counter()
        out = engine.cycle(now)
        if done >= mark - WINDOW:   # only the stretch measured is kept (the bench's own memory stays flat)
            cycles.append((done, time.perf_counter() - began))
        done += len(out.retired)
        for cmd in out.commands:
            sim.execute(cmd.module, list(cmd.path), scenario.profile)
        feed(now)
        if done >= mark:   # the cycles of the last WINDOW requests served: equal stretches
            recent = sorted(dt for n, dt in cycles if n >= mark - WINDOW)
            rows.append((mark, sum(recent) / len(recent), recent[int(0.99 * (len(recent) - 1))],
                         len(engine.state.requests), peak_mb()))
            cycles = [(n, dt) for n, dt in cycles if n >= mark - WINDOW]
            mark = next(marks, total + 1)
        nxt = engine.wake(now)
        clock.set(nxt if nxt is not None else now)
    base = rows[0]
    out = [f"requests served (demo cell, fed without end, {backlog} queued per module; cycles of the last "
           f"{WINDOW} requests before each row; ratios to the first row):",
           f"{'served':>8} {'cycle mean ms':>14} {'x':>6} {'cycle p99 ms':>13} {'x':>6} {'in state':>9} {'peak MB':>8}"]
    for n, mean, p99, held, mb in rows:
        out.append(f"{n:>8} {mean * 1e3:>14.3f} {mean / base[1]:>6.2f} {p99 * 1e3:>13.3f} {p99 / base[2]:>6.2f} "
                   f"{held:>9} {mb:>8.1f}")
    return out


def one_queue(sizes=(250, 500, 1000, 2000, 5000)) -> list[str]:
    rows = []
    for q in sizes:
        rng = random.Random(q)
        doc = {"workspace": {"width": 1200, "height": 900, "clearance": 2},
               "modules": [{"id": "m1", "size": [100, 100], "cable": "south", "at": [300, 300]},
                           {"id": "m2", "size": [100, 100], "cable": "north", "at": [900, 600]}],
               "profile": [[2000, 400], [1000, 800]],
               "requests": [{"process": "p1", "module": "m1", "to": [rng.uniform(60, 600), rng.uniform(60, 400)]}
                            for _ in range(q)]}
        scenario = load_scenario(json.loads(json.dumps(doc)))
        began = time.perf_counter()
        run = simulate(scenario)
        rows.append((q, time.perf_counter() - began, run.cycles))
    base = rows[0][1] / rows[0][0]
    out = ["one module's queue (all sent at t = 0, run to completion; per request as a ratio to the first row):",
           f"{'queue':>7} {'total s':>8} {'per request ms':>15} {'x':>6}"]
    for q, secs, _ in rows:
        out.append(f"{q:>7} {secs:>8.2f} {secs / q * 1e3:>15.3f} {secs / q / base:>6.2f}")
    out.append("before this engine (issue 12's measurements of tether schedule): 250, 500, 1000, 2000 requests "
               "took 0.6, 1.6, 5.8, 27.8 s; 5000 did not finish in a minute")
    return out


def main() -> None:
    total = int(os.environ.get("LONG_RUN_REQUESTS", "100000"))
    lines = served(total) + [""]
    # The same with the collector tuned as the daemon will tune it: a
    # generation-2 collection of a heap full of (bounded) caches pauses a
    # cycle for milliseconds; frozen start-up objects and rarer collections
    # take that away.
    gc.collect()
    gc.freeze()
    before = gc.get_threshold()
    gc.set_threshold(50_000, 50, 1_000)
    try:
        tuned = served(total)
    finally:
        gc.set_threshold(*before)
        gc.unfreeze()
    lines += [tuned[0].replace("):", "; collector frozen after start-up, thresholds 50000/50/1000):", 1)] + tuned[1:]
    lines += [""] + one_queue()
    report = "\n".join(lines)
    print(report)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "long_run.txt").write_text(report + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
