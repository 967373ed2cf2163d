"""The demo cell: what `make demo` shows (and `make run`, until the daemon exists).

Eight modules with cables on all four edges of a 1200 x 900 mm platen, a few
hundred requests from three processes (one of them takes two modules for
itself, works with them and lets them go), run to completion by the
reference model on the kinematic simulator. Prints a summary, writes a
Gantt chart of the schedule and a picture of the cell.
"""

from __future__ import annotations

import argparse
import os
import random
import sys
from collections import defaultdict

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))   # the repository

from tether.model.events import Commit, Complete, Reject, Start  # noqa: E402
from tether.model.kinematics import Profile, path_time  # noqa: E402
from tether.model.scenario import load_scenario  # noqa: E402
from tether.model.scheduler import Status  # noqa: E402
from tether.model.world import Scenario  # noqa: E402
from bench.bounds import travel_bound  # noqa: E402
from tether.runtime.schedule import Run, simulate  # noqa: E402

from tether.runtime.cells import HEIGHT, MODULES, PROFILE, WIDTH  # noqa: E402  (the daemon's demo cell)


def demo_scenario(requests: int = 300, seed: int = 7, owning: bool = True, depth: float = 1.0) -> Scenario:
    """The demo cell's scenario. ``depth`` scales how far into the cell the
    destinations reach (1: up to 380 mm from a south or north edge, 480 mm
    from a west or east one), and so how much the modules' working areas
    overlap."""
    rng = random.Random(seed)
    modules = [{"id": i, "size": list(s), "cable": c, "at": list(a)} for i, c, a, s in MODULES]
    reqs = []
    owned = {"m7", "m8"}
    for k in range(requests):
        # p3 acquires m7 and m8 early, works them, releases them near the end.
        if not owning:
            process = rng.choice(["p1", "p2", "p3"])
            mid = rng.choice([m[0] for m in MODULES])
            attrs = rng.choice([[], [], ["notify"], ["non_disturbing"], ["straight_line"], ["simple"]])
            reqs.append(_req(process, mid, _near(rng, mid, depth), attrs))
            continue
        if k == 5:
            reqs += [_req("p3", "m7", _near(rng, "m7", depth), ["acquire", "notify"]),
                     _req("p3", "m8", _near(rng, "m8", depth), ["acquire", "notify"])]
            continue
        if k == requests - 20:
            reqs += [_req("p3", "m7", _near(rng, "m7", depth), ["release"]),
                     _req("p3", "m8", _near(rng, "m8", depth), ["release"])]
            continue
        process = rng.choice(["p1", "p2", "p3"] if 5 < k < requests - 20 else ["p1", "p2"])
        mid = rng.choice(sorted(owned)) if process == "p3" else rng.choice([m[0] for m in MODULES])
        attrs = rng.choice([[], [], ["notify"], ["non_disturbing"], ["straight_line"], ["immediate"], ["simple"]])
        reqs.append(_req(process, mid, _near(rng, mid, depth), attrs))
    doc = {"workspace": {"width": WIDTH, "height": HEIGHT, "clearance": 2},
           "modules": modules, "profile": PROFILE, "requests": reqs}
    return load_scenario(doc)


def _req(process, module, to, attrs):
    return {"process": process, "module": module, "to": to, "attributes": attrs}


def _near(rng: random.Random, mid: str, depth: float = 1.0) -> list[float]:
    """A destination in the module's working area: its home region, stretched."""
    _, cable, (hx, hy), (w, h) = next(m for m in MODULES if m[0] == mid)
    if cable in ("south", "north"):
        x = min(WIDTH - w / 2, max(w / 2, hx + rng.uniform(-260, 260)))
        d = rng.uniform(h / 2 + 10, max(h / 2 + 10, 380 * depth))
        y = d if cable == "south" else HEIGHT - d
    else:
        y = min(HEIGHT - h / 2, max(h / 2, hy + rng.uniform(-200, 200)))
        d = rng.uniform(w / 2 + 10, max(w / 2 + 10, 480 * depth))
        x = d if cable == "west" else WIDTH - d
    return [round(x), round(y)]


def summarise(scenario: Scenario, run: Run, any_order: bool = False) -> dict:
    """What a run did, with its baselines. ``any_order``: also the lower
    bound for the same moves in the best order (a Held-Karp bound per
    module, about 30 ms each; None unless asked)."""
    profile: Profile = scenario.profile
    requests = run.requests
    by_status = defaultdict(int)
    for e in requests.values():
        by_status[e.status.value] += 1
    commits = {e.move: e for e in run.events if isinstance(e, Commit)}
    per_request = defaultdict(list)
    for c in commits.values():
        per_request[c.request].append(c)
    cascades = [cs for cs in per_request.values() if len(cs) > 1]
    # Lower bound: each module's own requested moves, done one after another
    # at minimum (straight-line) time, with nothing else in the way.
    start = {m.id: m.at for m in scenario.modules}
    last = dict(start)
    own = defaultdict(float)
    visited: dict[str, list] = defaultdict(list)
    for e in run.events:
        if isinstance(e, Complete):
            if requests[commits[e.move].request].module == e.module:
                own[e.module] += path_time(profile, (last[e.module], e.at))
                visited[e.module].append(e.at)
            last[e.module] = e.at
    serial = sum(path_time(profile, c.path) for c in commits.values())
    bound = max(own.values(), default=0.0)
    # The same moves in whatever order is best: what the order of service
    # can gain, which the in-order bound does not credit.
    best_order = None
    if any_order:
        best_order = max((travel_bound(profile.segment_time, start[mid], pts) for mid, pts in visited.items()),
                         default=0.0)
    return {"requests": len(requests), "done": by_status["done"], "rejected": by_status["rejected"],
            "waiting": by_status["queued"] + by_status["committed"] + by_status["moving"],
            "moves": len(commits), "displacements": sum(len(cs) - 1 for cs in cascades),
            "cascades": len(cascades), "deepest": max((len(cs) for cs in cascades), default=1),
            "makespan": run.makespan, "lower_bound": bound, "any_order_bound": best_order, "serial": serial,
            "reject_reasons": _reasons(run)}


def _reasons(run: Run) -> dict[str, int]:
    out: dict[str, int] = defaultdict(int)
    for e in run.events:
        if isinstance(e, Reject):
            out[e.reason.split(":")[0]] += 1
    return dict(out)


def report(s: dict) -> str:
    lines = [
        "tether demo cell: 8 modules (cables on all four edges), 3 processes",
        f"  requests   {s['requests']:>5}   done {s['done']}, rejected {s['rejected']}, still waiting {s['waiting']}",
        f"  moves      {s['moves']:>5}   of which displacements {s['displacements']} "
        f"in {s['cascades']} cascades (deepest: {s['deepest']} moves)",
        f"  makespan   {s['makespan']:>8.2f} s",
        f"  lower bound{s['lower_bound']:>8.2f} s   (busiest module's own moves back to back)"
        f"   ratio {s['makespan'] / s['lower_bound']:.2f}" if s["lower_bound"] else "",
        f"             {s['any_order_bound']:>8.2f} s   (the same moves in the best order)"
        f"   ratio {s['makespan'] / s['any_order_bound']:.2f}" if s["any_order_bound"] else "",
        f"  serial     {s['serial']:>8.2f} s   (one module at a time)   speed-up {s['serial'] / s['makespan']:.2f}x"
        if s["makespan"] else "",
    ]
    if s["reject_reasons"]:
        lines.append("  rejections: " + "; ".join(f"{k} x{v}" for k, v in sorted(s["reject_reasons"].items())))
    return "\n".join(line for line in lines if line)


def gantt(scenario: Scenario, run: Run, path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    starts = {e.move: e.t for e in run.events if isinstance(e, Start)}
    commits = {e.move: e for e in run.events if isinstance(e, Commit)}
    ids = [m.id for m in scenario.modules]
    fig, ax = plt.subplots(figsize=(12, 4.2))
    colors = {"p1": "#4C78A8", "p2": "#F58518", "p3": "#54A24B"}
    for e in run.events:
        if isinstance(e, Complete) and e.move in starts:
            c = commits[e.move]
            req = run.requests[c.request]
            displaced = req.module != e.module
            y = ids.index(e.module)
            ax.barh(y, e.t - starts[e.move], left=starts[e.move], height=0.62,
                    color="#B0B0B0" if displaced else colors.get(req.process, "#888"),
                    edgecolor="#333" if displaced else "none", linewidth=0.4, hatch="///" if displaced else None)
    ax.set_yticks(range(len(ids)), ids)
    ax.invert_yaxis()
    ax.set_xlabel("time (s)")
    ax.set_title(f"tether demo schedule: makespan {run.makespan:.1f} s")
    handles = [plt.Rectangle((0, 0), 1, 1, color=c) for c in colors.values()]
    handles.append(plt.Rectangle((0, 0), 1, 1, facecolor="#B0B0B0", edgecolor="#333", hatch="///"))
    ax.legend(handles, [*colors, "displacement"], loc="upper right", ncol=4, fontsize=8)
    ax.grid(True, axis="x", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def picture(scenario: Scenario, run: Run, path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle
    ws = scenario.workspace
    fig, ax = plt.subplots(figsize=(8, 6.4))
    ax.add_patch(Rectangle((0, 0), ws.width, ws.height, facecolor="#F4F1EA", edgecolor="#333", linewidth=1.5))
    palette = ["#4C78A8", "#F58518", "#54A24B", "#E45756", "#72B7B2", "#B279A2", "#FF9DA6", "#9D755D"]
    for k, m in enumerate(scenario.modules):
        color = palette[k % len(palette)]
        for e in run.events:
            if isinstance(e, Commit) and e.module == m.id:
                xs, ys = zip(*e.path)
                ax.plot(xs, ys, color=color, alpha=0.18, linewidth=1)
        at = run.state.modules[m.id].at
        s = m.shadow(ws, at)
        f = m.footprint(at)
        ax.add_patch(Rectangle((s.x0, s.y0), s.width, s.height, facecolor=color, alpha=0.18, edgecolor="none"))
        ax.add_patch(Rectangle((f.x0, f.y0), f.width, f.height, facecolor=color, edgecolor="#222", linewidth=1))
        owner = run.state.modules[m.id].owner
        ax.text(at[0], at[1], m.id + (f"\n({owner})" if owner else ""), ha="center", va="center",
                fontsize=9, color="white", weight="bold")
    ax.set_xlim(-20, ws.width + 20)
    ax.set_ylim(-20, ws.height + 20)
    ax.set_aspect("equal")
    ax.set_title("The demo cell at the end: footprints, cable shadows, paths travelled")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="tether-demo", description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out", help="folder for the Gantt chart and the picture")
    parser.add_argument("--requests", type=int, default=300)
    parser.add_argument("--seed", type=int, default=7)
    args = parser.parse_args(argv)
    scenario = demo_scenario(args.requests, args.seed)
    run = simulate(scenario)
    print(report(summarise(scenario, run, any_order=True)))
    os.makedirs(args.out, exist_ok=True)
    g, p = os.path.join(args.out, "demo-gantt.png"), os.path.join(args.out, "demo-cell.png")
    gantt(scenario, run, g)
    picture(scenario, run, p)
    print(f"  wrote {g} and {p}")
    waiting = [e for e in run.requests.values() if e.status is Status.QUEUED]
    for e in waiting[:5]:
        print(f"  waiting: {e.id} ({e.process} -> {e.module}): {run.state.waiting_reason(e)[0]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
