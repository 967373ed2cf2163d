"""Contour build and plan, n = 8 .. 512 at constant density (issue 3's benchmark).

Prints a table and writes bench/results/plan.txt and plan.png. Figures:
- build: the planning module's view (frames, C-space notches, envelope);
- naive: the same contour built by the paper's one-at-a-time merge, O(n^2);
- plan: build + planner;
- e2e: `tether plan` in JSON-lines mode (JSON parsing, scenario checking,
  build, plan, JSON answer), through the CLI's own serve() in this process.
Each time is also given as a ratio to a calibration loop run in the same
process, so figures compare across machines. Growth exponents are
least-squares slopes of log time over log n for n >= 16.
"""

from __future__ import annotations

import io
import json
import math
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))   # the repository

from bench.workloads import cell, with_plan_request  # noqa: E402

from tether.model.contour import envelope_incremental, from_pieces  # noqa: E402
from tether.model.cspace import Obstacle, Stand, Sweep, view  # noqa: E402
from tether.model.planner import plan  # noqa: E402
from tether.model.scenario import load_scenario  # noqa: E402
from tether.runtime.cli import serve  # noqa: E402
from tether.runtime.plan import plan_answer  # noqa: E402

NS = (8, 16, 32, 64, 128, 512)
CASES = 40


def calibration() -> float:
    """Seconds for a fixed pure-Python workload (the baseline of the ratios)."""
    def work():
        total = 0.0
        for i in range(20000):
            total += i * 0.5
        return total
    return best_of(work, 7)


def best_of(fn, repeat: int) -> float:
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def per_call(fn, items, repeat: int = 5) -> float:
    def run():
        for it in items:
            fn(it)
    return best_of(run, repeat) / len(items)


def main() -> None:
    base = calibration()
    rows = []
    for n in NS:
        docs = [with_plan_request(cell(n, seed), seed) for seed in range(CASES)]
        scenarios = [load_scenario(d) for d in docs]
        cases = []
        for s in scenarios:
            r = s.requests[0]
            m = s.module(r.module)
            obs = [Obstacle(o, Sweep(o.path) if o.path else Stand(o.at)) for o in s.modules if o.id != m.id]
            cases.append((s, m, obs, r.to))
        build = per_call(lambda c: view(c[0].workspace, c[1], c[2]), cases)
        views = [view(c[0].workspace, c[1], c[2]) for c in cases]

        def naive(i):
            v = views[i]
            parts = [from_pieces(v.contour.lo, v.contour.hi, v.ymax, seg, mid)
                     for mid, segs in v.parts for seg in segs]
            envelope_incremental([from_pieces(v.contour.lo, v.contour.hi, v.ymax, (), None)] + parts)

        def prebuilt(i):  # the per-segment contours the naive build starts from
            v = views[i]
            [from_pieces(v.contour.lo, v.contour.hi, v.ymax, seg, mid) for mid, segs in v.parts for seg in segs]

        naive_t = per_call(naive, range(len(views)), 3) - per_call(prebuilt, range(len(views)), 3)
        plan_t = per_call(lambda c: plan(view(c[0].workspace, c[1], c[2]), c[1].at, c[3], c[0].profile), cases)
        text = "\n".join(json.dumps(d) for d in docs) + "\n"
        out = io.StringIO()
        e2e = best_of(lambda: serve(text, plan_answer, io.StringIO(), io.StringIO()), 5) / len(docs)
        serve(text, plan_answer, out, io.StringIO())
        answers = [json.loads(line) for line in out.getvalue().splitlines()]
        found = sum(1 for a in answers if a.get("path"))
        rows.append((n, build, naive_t, plan_t, e2e, found, len(docs),
                     sum(len(v.contour) for v in views) / len(views)))

    def slope(col):
        pts = [(math.log(r[0]), math.log(r[col])) for r in rows if r[0] >= 16]
        mx = sum(p[0] for p in pts) / len(pts)
        my = sum(p[1] for p in pts) / len(pts)
        return sum((x - mx) * (y - my) for x, y in pts) / sum((x - mx) ** 2 for x, _ in pts)

    lines = [f"calibration loop: {base * 1e6:.0f} us (ratios below are time / calibration)",
             f"{'n':>5} {'pieces':>7} {'build us':>9} {'naive us':>9} {'naive/build':>11} "
             f"{'plan us':>8} {'e2e us':>8} {'e2e/cal':>8} {'found':>7}"]
    for n, b, nv, p, e, f, c, pieces in rows:
        lines.append(f"{n:>5} {pieces:>7.1f} {b * 1e6:>9.1f} {nv * 1e6:>9.1f} {nv / b:>11.2f} "
                     f"{p * 1e6:>8.1f} {e * 1e6:>8.1f} {e / base:>8.3f} {f:>3}/{c:<3}")
    lines.append(f"growth exponents (n >= 16): build {slope(1):.2f}, naive {slope(2):.2f}, "
                 f"plan {slope(3):.2f}, e2e {slope(4):.2f}")
    report = "\n".join(lines)
    print(report)
    os.makedirs(os.path.join(os.path.dirname(__file__), "results"), exist_ok=True)
    with open(os.path.join(os.path.dirname(__file__), "results", "plan.txt"), "w") as fh:
        fh.write(report + "\n")
    _plot(rows)


def _plot(rows) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    ns = [r[0] for r in rows]
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for col, label, style in ((1, "contour build", "o-"), (2, "naive O(n²) build", "s--"),
                              (3, "build + plan", "^-"), (4, "tether plan end to end", "d-")):
        ax.loglog(ns, [r[col] * 1e6 for r in rows], style, label=label)
    ax.set_xlabel("modules n")
    ax.set_ylabel("µs per call")
    ax.set_title("Obstacle contour and planner, constant density")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(os.path.dirname(__file__), "results", "plan.png"), dpi=120)


if __name__ == "__main__":
    main()
