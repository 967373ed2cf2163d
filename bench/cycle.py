"""Control-cycle compute time with many requests that cannot be served yet.

The daemon runs a control cycle every 10 ms tick; what one cycle costs
(``Engine.cycle``: verdicts, starts, commits, §3.3) bounds how late the
next tick can be. The workload here is the hard case for it: a cell of n
modules (n = 8, 32; bench/workloads.py, 40 % of them moving at time 0)
kept fed with BACKLOG requests per module to random destinations anywhere
on the platen, so that at any time most open requests are blocked (their
destination occupied by another module, the workspace split, no place to
displace a module to) and wait, re-examined by every cycle, while the rest
are served. The engine drives the kinematic simulator under a manual
clock that advances 10 ms per cycle, as the daemon's tick would; every
``engine.cycle(now)`` is timed with time.perf_counter. The collector is
frozen after start-up and switched off, as the daemon serves
(runtime/daemon/main.py).

Two policies: the offline settings (``Settings()``, tether schedule's:
everything that can be decided is decided in the cycle) and the daemon's
(``REALTIME``: displacement searches are left to the caller, here run
between cycles and timed on their own as the daemon's worker thread runs
them, and a cycle asks at most two questions afresh and makes one commit).

The first table gives p50 / p90 / p99 / max per n in ms, over all cycles
and split into *quiet* cycles (nothing arrived, finished or was decided
since the cycle before: what the memo of answers serves) and the others
(a module's world changed: answers that depend on it are searched again).
The second gives, as the ratio to compare across machines, the same
percentiles of the first cycles of each run against the same cycles run
by the unmemoised decision procedure (``Settings(memo=False)``: every
decision searched afresh) in the same process. The memo changes no
decision (the two runs' traces are compared here, and
tests/test_cycle_memo.py checks it on more worlds), so the two runs take
exactly the same cycles.

Run: .venv/bin/python bench/cycle.py [--cycles N] [--seeds K] [--baseline-cycles K] [--sizes 8,32] [--out FILE]
Writes bench/results/cycle.txt. Wall-clock figures to read, never compared in a test.
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import random
import sys
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.workloads import cell  # noqa: E402
from tether.model.engine import REALTIME, Engine, Settings  # noqa: E402
from tether.model.geometry import ContourGeometry  # noqa: E402
from tether.model.search import search  # noqa: E402
from tether.model.events import Event  # noqa: E402
from tether.model.scenario import load_scenario  # noqa: E402
from tether.model.world import Request  # noqa: E402
from tether.runtime.clock import ManualClock  # noqa: E402
from tether.runtime.drivers.simulated import SimulatedController  # noqa: E402

RESULTS = ROOT / "bench" / "results"
TICK = 0.01        # s of simulated time per cycle: the daemon's 100 Hz tick
BACKLOG = 4        # open requests per module, topped up after every cycle
MARGIN = 60.0      # destinations stay this far inside the platen (modules are 100 mm wide)


@dataclass
class Run:
    times: list[float]        # s of wall time per cycle
    quiet: list[bool]         # per cycle: nothing arrived, finished or was decided since the one before
    events: list[Event]       # the trace
    waiting: float            # mean share of the open requests waiting in a queue after a cycle
    searches: list[float]     # s of wall time per search left to the caller (REALTIME), run between cycles


def run(n: int, seed: int, cycles: int, settings: Settings = Settings()) -> Run:
    """One seeded run of ``cycles`` control cycles, 10 ms of simulated time apart."""
    doc = cell(n, seed, moving_share=0.4)
    scenario = load_scenario(json.loads(json.dumps(doc)))
    rng = random.Random(seed)
    engine = Engine(scenario, settings)
    clock = ManualClock()
    sim = SimulatedController({m.id: m.at for m in scenario.modules}, clock)
    for mv in engine.state.moves.values():   # motions under way at time 0
        sim.execute(mv.module, list(mv.path), scenario.profile)
    side = doc["workspace"]["width"]
    ids = [m.id for m in scenario.modules]
    times: list[float] = []
    quiet: list[bool] = []
    events: list[Event] = []
    searches: list[float] = []
    waiting = 0.0
    worker = ContourGeometry.of(scenario)

    def feed(now: float) -> None:
        for _ in range(BACKLOG * n - len(engine.requests)):
            to = (rng.uniform(MARGIN, side - MARGIN), rng.uniform(MARGIN, side - MARGIN))
            attributes = ("notify",) if rng.random() < 0.3 else ()
            events.extend(engine.submit(Request(rng.choice(("p1", "p2", "p3")), rng.choice(ids), to, attributes),
                                        now).events)

    feed(0.0)
    before = None
    for _ in range(cycles):
        now = clock.now()
        for c in sim.poll_completed():
            events.extend(engine.completed(c.module_id, c.at, c.t).events)
        quiet.append(engine.state.modules is before)   # every arrival, completion and commit replaces it
        began = time.perf_counter()
        out = engine.cycle(now)
        times.append(time.perf_counter() - began)
        events.extend(out.events)
        for cmd in out.commands:
            sim.execute(cmd.module, list(cmd.path), scenario.profile, start=now)
        for job in engine.searches():   # the daemon's worker thread, here between cycles
            if engine.wanted(job):
                began = time.perf_counter()
                found = search(job, worker)
                searches.append(time.perf_counter() - began)
                engine.answer(found)
        if engine.requests:
            waiting += len(engine.state.queued()) / len(engine.requests)
        feed(now)
        before = engine.state.modules
        clock.advance(TICK)
    return Run(times, quiet, events, waiting / cycles, searches)


def pct(xs: list[float], p: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(math.ceil(p / 100 * len(xs))) - 1)]


def unmemoised() -> Settings:
    """The decision procedure without its memo (older code has no switch: then the default)."""
    try:
        return Settings(memo=False)
    except TypeError:
        return Settings()


BEFORE = ("before this memo (commit 78a558b; this bench run against it on the same machine, minutes apart): "
          "n = 8 p50 0.206 ms, p90 0.340, p99 2.579, max 14.1 (quiet p99 0.476); "
          "n = 32 p50 2.356 ms, p90 3.725, p99 38.7, max 421 (quiet p99 8.705)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cycles", type=int, default=1500, help="control cycles per run (default 1500: 15 s simulated)")
    ap.add_argument("--seeds", type=int, default=3, help="seeded worlds per n (default 3)")
    ap.add_argument("--baseline-cycles", type=int, default=300,
                    help="cycles of each run also run unmemoised, for the ratio (default 300)")
    ap.add_argument("--sizes", default="8,32", help="module counts (default 8,32)")
    ap.add_argument("--out", default=str(RESULTS / "cycle.txt"))
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]

    run(8, 99, 200)        # warm-up, untimed: the first run of a process is slower
    gc.collect()
    gc.freeze()
    gc.disable()   # as the daemon serves (runtime/daemon/main.py): its steps make no cyclic garbage
    k = args.baseline_cycles
    lines = [f"control-cycle compute time (Engine.cycle), {BACKLOG} open requests per module to random destinations, "
             f"{TICK * 1e3:g} ms of simulated time per cycle, {args.cycles} cycles x {args.seeds} seeds per n; "
             "collector frozen and off as the daemon serves; offline settings; quiet: nothing arrived, finished or was decided since "
             "the cycle before:",
             f"{'n':>4} {'cycles':>7} {'waiting':>8} {'served':>7} {'p50 ms':>8} {'p90 ms':>8} {'p99 ms':>8} "
             f"{'max ms':>8}  {'quiet':>6} {'p50 ms':>8} {'p99 ms':>8}  {'other':>6} {'p50 ms':>8} {'p99 ms':>8}"]
    ratios = [f"the same, first {k} cycles of each run, against the unmemoised decision procedure "
              "(Settings(memo=False)) in this process:",
              f"{'n':>4} {'p50 ms':>8} {'off ms':>8} {'x':>6} {'p99 ms':>8} {'off ms':>8} {'x':>6}  traces"]
    realtime = [f"the daemon's settings (REALTIME: displacement searches left to the caller and run between "
                f"cycles, as the daemon's worker thread runs them; at most {REALTIME.budget} questions asked "
                "afresh and one commit per cycle), same worlds and load:",
                f"{'n':>4} {'cycles':>7} {'waiting':>8} {'served':>7} {'p50 ms':>8} {'p90 ms':>8} {'p99 ms':>8} "
                f"{'max ms':>8}  {'searches':>8} {'p50 ms':>8} {'p99 ms':>8} {'max ms':>8}  {'p99 x offline':>13}"]
    for n in sizes:
        times, quiet, head, base, served, waiting, same = [], [], [], [], 0, 0.0, True
        rt, rs, rserved, rwaiting = [], [], 0, 0.0
        for seed in range(1, args.seeds + 1):
            q = run(n, seed, args.cycles, REALTIME)
            rt += q.times
            rs += q.searches
            rserved += sum(1 for e in q.events if type(e).__name__ == "Complete")
            rwaiting += q.waiting / args.seeds
            r = run(n, seed, args.cycles)
            times += r.times
            quiet += r.quiet
            head += r.times[:k]
            served += sum(1 for e in r.events if type(e).__name__ == "Complete")
            waiting += r.waiting / args.seeds
            b = run(n, seed, k, unmemoised())
            base += b.times
            same = same and [e.to_json() for e in b.events] == [e.to_json() for e in r.events[:len(b.events)]]
        calm = [t for t, q in zip(times, quiet) if q]
        busy = [t for t, q in zip(times, quiet) if not q]
        lines.append(f"{n:>4} {len(times):>7} {waiting:>7.0%} {served:>7} {pct(times, 50) * 1e3:>8.3f} "
                     f"{pct(times, 90) * 1e3:>8.3f} {pct(times, 99) * 1e3:>8.3f} {max(times) * 1e3:>8.3f}  "
                     f"{len(calm) / len(times):>6.0%} {pct(calm, 50) * 1e3:>8.3f} {pct(calm, 99) * 1e3:>8.3f}  "
                     f"{len(busy) / len(times):>6.0%} {pct(busy, 50) * 1e3:>8.3f} {pct(busy, 99) * 1e3:>8.3f}")
        realtime.append(f"{n:>4} {len(rt):>7} {rwaiting:>7.0%} {rserved:>7} {pct(rt, 50) * 1e3:>8.3f} "
                        f"{pct(rt, 90) * 1e3:>8.3f} {pct(rt, 99) * 1e3:>8.3f} {max(rt) * 1e3:>8.3f}  "
                        f"{len(rs):>8} {pct(rs, 50) * 1e3:>8.3f} {pct(rs, 99) * 1e3:>8.3f} {max(rs) * 1e3:>8.3f}  "
                        f"{pct(rt, 99) / pct(times, 99):>13.2f}")
        print(realtime[-1], flush=True)
        ratios.append(f"{n:>4} {pct(head, 50) * 1e3:>8.3f} {pct(base, 50) * 1e3:>8.3f} "
                      f"{pct(head, 50) / pct(base, 50):>6.2f} {pct(head, 99) * 1e3:>8.3f} {pct(base, 99) * 1e3:>8.3f} "
                      f"{pct(head, 99) / pct(base, 99):>6.2f}  {'identical' if same else 'DIFFERENT'}")
        print(lines[-1], flush=True)
    report = "\n".join(lines + [""] + realtime + [""] + ratios + ["", BEFORE])
    print(report)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(report + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
