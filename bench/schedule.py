"""Scheduler benchmarks (issue 4): commit-decision latency and throughput.

- Latency: every commit decision (the three steps of §3.3.1, cascades
  included) timed while random workloads run to completion on the
  simulator, n = 8 .. 128 at constant density; p50 / p99 and the growth
  exponent (the paper's bound is n^3).
- Throughput: the 8-module demo cell with many requests from three
  processes: makespan against the lower bound (the busiest module's own
  minimum move times back to back) and against a serial controller (every
  move one after another); a Gantt chart of the schedule.
Ratios are against baselines from the same run, so they compare across machines.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import random
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))   # the repository

from bench.workloads import PITCH, cell  # noqa: E402

import tether.model.search as search  # noqa: E402
import tether.model.policy as policy  # noqa: E402
from tether.model.scenario import load_scenario  # noqa: E402
from bench import demo  # noqa: E402
from tether.model.engine import Settings  # noqa: E402
from tether.runtime.schedule import simulate  # noqa: E402

RESULTS = os.path.join(os.path.dirname(__file__), "results")


def workload(n: int, seed: int, per_module: int = 2) -> dict:
    rng = random.Random(seed)
    doc = cell(n, seed, moving_share=0.0)
    side = doc["workspace"]["width"]
    reqs = []
    for _ in range(per_module * n):
        m = rng.choice(doc["modules"])
        x, y = m["at"]
        shift = rng.uniform(-0.6, 0.6) * PITCH
        reach = rng.uniform(60, side * 0.45)
        if m["cable"] == "south":
            to = [x + shift, reach]
        elif m["cable"] == "north":
            to = [x + shift, side - reach]
        elif m["cable"] == "west":
            to = [reach, y + shift]
        else:
            to = [side - reach, y + shift]
        to = [min(side - 60, max(60, to[0])), min(side - 60, max(60, to[1]))]
        reqs.append({"process": rng.choice(["p1", "p2", "p3"]), "module": m["id"], "to": to,
                     "attributes": rng.choice([[], [], ["notify"], ["non_disturbing"]])})
    doc["requests"] = reqs
    return doc


def timed_decisions(doc: dict) -> tuple[list[float], list[float], object]:
    """Every decision the policy asks for, and the fresh searches among them
    (the rest are answered by the memo of time-independent answers, search.Answers)."""
    samples: list[float] = []
    fresh: list[float] = []
    real, real_find = policy.find_commitment, search._find

    def timed(*args, **kw):
        t0 = time.perf_counter()
        out = real(*args, **kw)
        samples.append(time.perf_counter() - t0)
        return out

    def timed_find(*args, **kw):
        t0 = time.perf_counter()
        out = real_find(*args, **kw)
        fresh.append(time.perf_counter() - t0)
        return out

    policy.find_commitment, search._find = timed, timed_find
    try:
        run = simulate(load_scenario(doc))
    finally:
        policy.find_commitment, search._find = real, real_find
    return samples, fresh, run


def pct(xs: list[float], p: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(math.ceil(p / 100 * len(xs))) - 1)]


def pibt_peer(rows) -> list[str]:
    """pymapf's PIBT (Okumura et al.) on a grid of the same size and agent count, per decision.

    One PIBT step decides the next cell of every agent; one tether decision
    commits (or refuses) one request with exact geometry, cascades included.
    The grid has the cell's size at one module footprint (100 mm) per cell.
    """
    import pymapf
    from pymapf.algorithms.pibt import _DistanceOracle, pibt_step
    out = ["peer: pymapf PIBT, one step for all agents on a grid of the same size (100 mm cells):",
           f"{'n':>5} {'grid':>7} {'PIBT step ms':>13} {'per agent ms':>13} {'tether p50 ms':>14} {'tether p99 ms':>14}"]
    for n, p50, p99 in rows:
        side = int(cell(n, 0)["workspace"]["width"] // 100)
        grid = pymapf.GridMap([[0] * side for _ in range(side)])
        rng = random.Random(n)
        cells = [(x, y) for x in range(side) for y in range(side)]
        starts = rng.sample(cells, n)
        goals = dict(zip([f"a{i}" for i in range(n)], rng.sample(cells, n)))
        names = list(goals)
        positions = dict(zip(names, starts))
        dist = _DistanceOracle(grid, goals)
        prio = {a: rng.random() for a in names}
        steps, t0 = 0, time.perf_counter()
        while steps < 200:
            nxt = pibt_step(grid, names, positions, goals, prio, dist, rng=rng)
            if nxt is None:
                break
            for a in names:
                prio[a] = 0.0 if nxt[a] == goals[a] else prio[a] + 1
            positions = nxt
            steps += 1
        per = (time.perf_counter() - t0) / max(steps, 1)
        out.append(f"{n:>5} {side:>3}x{side:<3} {per * 1e3:>13.3f} {per / n * 1e3:>13.4f} "
                   f"{p50 * 1e3:>14.3f} {p99 * 1e3:>14.3f}")
    return out


def throughput(scenario, choose=None) -> tuple[float, int]:
    """makespan / lower bound, and how many requests never got served."""
    s = demo.summarise(scenario, simulate(scenario, Settings(choose=choose)))
    return s["makespan"] / s["lower_bound"], s["waiting"]


def in_order(policy: dict) -> list[str]:
    """The policy against the same policy serving each module's requests in
    order (window 1: the oldest that can start now): makespans, and ratios
    to each run's own lower bound (which, taken in the order the moves ran,
    is larger the more a module travels). ``policy``: seed -> (scenario,
    the policy's summary)."""
    out = ["  the policy against the same serving each module's requests in order (window 1):"]
    rows = []
    for seed, (scenario, a) in policy.items():
        b = demo.summarise(scenario, simulate(scenario, Settings(window=1)), any_order=True)
        rows.append((a["makespan"], b["makespan"], a["makespan"] / a["lower_bound"], b["makespan"] / b["lower_bound"],
                     a["makespan"] / a["any_order_bound"], b["makespan"] / b["any_order_bound"]))
        out.append(f"    seed {seed:>2}: makespan {a['makespan']:6.2f} s against {b['makespan']:6.2f} s "
                   f"(x{a['makespan'] / b['makespan']:.2f}); lower bounds in the order run {a['lower_bound']:.2f} s and "
                   f"{b['lower_bound']:.2f} s, in any order {a['any_order_bound']:.2f} s and {b['any_order_bound']:.2f} s")
    mean = [sum(r[k] for r in rows) / len(rows) for k in range(6)]
    out.append(f"    mean makespan {mean[0]:.2f} s against {mean[1]:.2f} s (x{mean[0] / mean[1]:.2f}); "
               f"makespan / lower bound in the order run x{mean[2]:.2f} against x{mean[3]:.2f}, "
               f"in any order x{mean[4]:.2f} against x{mean[5]:.2f}")
    return out


def tie_breaks(policy: dict, tries: int = 15) -> list[str]:
    """How much the policy's choice across modules can matter: per seed, the
    best of `tries` runs that choose at random among the modules' choices
    (a move that starts now still first), an oracle no online policy has."""
    out = [f"  choice across modules, per seed: the policy's, and the best and median of {tries} random choices:"]
    ours, best = [], []
    for seed, (scenario, s) in policy.items():
        ours.append(s["makespan"] / s["lower_bound"])
        rs = []
        for k in range(tries):
            rng = random.Random(k)
            rs.append(throughput(scenario, lambda picks, rng=rng: rng.choice(
                [i for i, p in enumerate(picks) if p[1].start_now] or range(len(picks))))[0])
        rs.sort()
        best.append(rs[0])
        out.append(f"    seed {seed:>2}: policy x{ours[-1]:.2f}, random best x{rs[0]:.2f}, median x{rs[len(rs) // 2]:.2f}")
    out.append(f"    mean: policy x{sum(ours) / len(ours):.2f}, best of {tries} random x{sum(best) / len(best):.2f}")
    return out


def overlap(policy: dict) -> list[str]:
    """Makespan / lower bound as the modules' working areas overlap more:
    destinations reaching a fraction of the demo cell's depth (the full
    depth is the demo cell itself: the policy's runs)."""
    out = ["  overlap of the working areas (destination depth, as a share of the demo cell's), 10 seeds:"]
    for depth in (0.6, 0.75, 0.85, 1.0):
        if depth == 1.0:
            rs = [(s["makespan"] / s["lower_bound"], s["waiting"]) for _, s in policy.values()]
        else:
            rs = [throughput(demo.demo_scenario(240, seed, owning=False, depth=depth)) for seed in policy]
        out.append(f"    depth x{depth:.2f}: makespan / lower bound mean x{sum(r for r, _ in rs) / len(rs):.2f}, "
                   f"worst x{max(r for r, _ in rs):.2f}; never served {sum(w for _, w in rs)} of {240 * len(rs)}")
    return out


def _ablated(job: tuple[int, dict]) -> tuple[float, float, int]:
    seed, tuning = job
    scenario = demo.demo_scenario(240, seed, owning=False)
    s = demo.summarise(scenario, simulate(scenario, Settings(**tuning)))
    return s["makespan"], s["makespan"] / s["lower_bound"], s["waiting"]


def ablation(seeds: int = 30) -> list[str]:
    """The policy with its parts taken away one at a time, over more seeds
    (two processes: run after the timed part)."""
    variants = [("the policy", {}),
                ("without the contention term", {"weight": 0.0}),
                ("ageing after 3 passes", {"patience": 3}),
                ("neither (the previous policy: shortest move first)", {"weight": 0.0, "patience": 3}),
                ("in order (window 1)", {"window": 1})]
    out = [f"  the policy's parts, {seeds} seeds:"]
    with multiprocessing.Pool(2) as pool:
        for name, tuning in variants:
            rs = pool.map(_ablated, [(seed, tuning) for seed in range(1, seeds + 1)])
            out.append(f"    {name:<52} makespan mean {sum(r[0] for r in rs) / seeds:6.2f} s, "
                       f"/ lower bound x{sum(r[1] for r in rs) / seeds:.2f}, never served {sum(r[2] for r in rs)}")
    return out


def main() -> None:
    os.makedirs(RESULTS, exist_ok=True)
    lines = ["commit-decision latency (find_commitment, cascades included), random workloads:",
             f"{'n':>5} {'decisions':>9} {'p50 ms':>8} {'p99 ms':>8} {'max ms':>8} "
             f"{'fresh':>7} {'fresh p50':>9} {'fresh p99':>9} {'cascades':>8} {'done':>9}"]
    rows = []
    timed_decisions(workload(8, 99))    # warm-up, untimed: the first run of a process is slower
    for n in (8, 16, 32, 64, 128):
        samples, fresh, runs_done, cascades, total = [], [], 0, 0, 0
        for seed in range(10 if n <= 16 else 3 if n <= 32 else 1):
            s, f, run = timed_decisions(workload(n, seed))
            samples += s
            fresh += f
            commits = {}
            for e in run.events:
                if type(e).__name__ == "Commit":
                    commits.setdefault(e.request, []).append(e)
            cascades += sum(1 for v in commits.values() if len(v) > 1)
            runs_done += sum(1 for e in run.requests.values() if e.status.value == "done")
            total += len(run.requests)
        rows.append((n, pct(samples, 50), pct(samples, 99)))
        lines.append(f"{n:>5} {len(samples):>9} {pct(samples, 50) * 1e3:>8.3f} {pct(samples, 99) * 1e3:>8.3f} "
                     f"{max(samples) * 1e3:>8.3f} {len(fresh):>7} {pct(fresh, 50) * 1e3:>9.3f} "
                     f"{pct(fresh, 99) * 1e3:>9.3f} {cascades:>8} {runs_done:>4}/{total:<4}")
    pts = [(math.log(n), math.log(p99)) for n, _, p99 in rows if n >= 16]
    mx = sum(p[0] for p in pts) / len(pts)
    my = sum(p[1] for p in pts) / len(pts)
    slope = sum((x - mx) * (y - my) for x, y in pts) / sum((x - mx) ** 2 for x, _ in pts)
    lines.append(f"growth exponent of p99 (n >= 16): {slope:.2f}   (the paper's bound: 3)")

    lines.append("")
    lines += pibt_peer(rows)
    lines.append("")
    lines.append("throughput, 8-module demo cell (cables on all four edges), 240 requests from 3 processes, 10 seeds:")
    ratios, speedups = [], []
    policy = {}          # seed -> (scenario, summary): the policy's runs, shared by the comparisons below
    for seed in range(1, 11):
        scenario = demo.demo_scenario(240, seed, owning=False)
        run = simulate(scenario)
        s = demo.summarise(scenario, run, any_order=True)
        policy[seed] = (scenario, s)
        ratios.append(s["makespan"] / s["lower_bound"])
        speedups.append(s["serial"] / s["makespan"])
        lines.append(f"  seed {seed:>2}: done {s['done']}/{s['requests']}, makespan {s['makespan']:6.2f} s, "
                     f"lower bound {s['lower_bound']:6.2f} s (x{ratios[-1]:.2f}), serial {s['serial']:7.2f} s "
                     f"(speed-up {speedups[-1]:.2f}x), {s['displacements']} displacements")
        if seed == 3:
            demo.gantt(scenario, run, os.path.join(RESULTS, "schedule-gantt.png"))
    lines.append(f"  makespan / lower bound: mean {sum(ratios) / len(ratios):.2f}, range {min(ratios):.2f}-{max(ratios):.2f}; "
                 f"speed-up over serial: mean {sum(speedups) / len(speedups):.2f}x, worst {min(speedups):.2f}x")
    lines += in_order(policy)
    lines += tie_breaks(policy)
    lines += overlap(policy)
    lines += ablation()
    scenario = demo.demo_scenario(300, 7, owning=True)
    run = simulate(scenario)
    s = demo.summarise(scenario, run)
    lines.append(f"  make run's cell (ownership, 300 requests): done {s['done']}/{s['requests']}, makespan {s['makespan']:.2f} s, "
                 f"x{s['makespan'] / s['lower_bound']:.2f} the lower bound, speed-up {s['serial'] / s['makespan']:.2f}x")
    report = "\n".join(lines)
    print(report)
    with open(os.path.join(RESULTS, "schedule.txt"), "w") as fh:
        fh.write(report + "\n")


if __name__ == "__main__":
    main()
