"""`make soak`: random real-coordinate workcells, run end to end for a time budget.

Each world (:mod:`tether.runtime.worlds`) goes through what a user runs:
the scenario as JSON text into the loader, ``tether plan`` on its first
request, ``tether schedule`` to quiescence, ``tether validate`` on the trace
(which must be complete), and an independent check of every sampled instant
with plain shadow rectangles (:mod:`tether.runtime.monitor`). A world
*fails* when anything raises (a crash), two shadows overlap (a collision),
the validator refuses the trace, a request ends neither done, rejected nor
waiting with a reason, or a planned path does not start at the module and
end at the destination exactly. Each failure is written as a scenario file
that reproduces it (``tether schedule FILE``), its ``description`` saying
what failed.

The report: worlds, requests, simulated module-seconds of motion,
collisions, crashes, other failures, and the slowest control cycle (wall
time; a measurement to read, never compared).
"""

from __future__ import annotations

import argparse
import json
import random
import sys
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from tether.model.engine import REALTIME, Settings
from tether.model.events import Cancel, Quiesce, Reject
from tether.model.scenario import scenario_from_json
from tether.runtime.monitor import Monitor
from tether.runtime.plan import plan_answer
from tether.runtime.schedule import simulate
from tether.model.replay import validate
from tether.runtime.worlds import RandomSource, world


@dataclass
class Report:
    worlds: int = 0
    requests: int = 0
    module_seconds: float = 0.0
    cycles: int = 0
    collisions: int = 0
    crashes: int = 0
    failures: list[tuple[int, str]] = field(default_factory=list)   # (seed, what)
    slowest: float = 0.0
    slowest_seed: int | None = None

    def __str__(self) -> str:
        return (f"worlds {self.worlds}, requests {self.requests}, module-seconds {self.module_seconds:.1f}, "
                f"control cycles {self.cycles}, collisions {self.collisions}, crashes {self.crashes}, "
                f"other failures {len(self.failures) - self.collisions - self.crashes}, "
                f"slowest cycle {self.slowest * 1e3:.1f} ms"
                + (f" (seed {self.slowest_seed})" if self.slowest_seed is not None else ""))


@dataclass
class Outcome:
    requests: int = 0
    module_seconds: float = 0.0
    cycles: int = 0
    slowest: float = 0.0
    collision: str | None = None
    crash: str | None = None
    problems: list[str] = field(default_factory=list)


POLICIES = {"offline": Settings(), "realtime": REALTIME}   # tether schedule's settings, and the daemon's


def check(doc: dict, settings: Settings = Settings()) -> Outcome:
    """Run one scenario document end to end; what went wrong, if anything."""
    out = Outcome(requests=len(doc.get("requests", [])))
    try:
        _run(doc, out, settings)
    except Exception as exc:   # a crash is what the soak looks for: keep it as a finding
        frame = traceback.extract_tb(exc.__traceback__)[-1]
        out.crash = f"{type(exc).__name__}: {exc} ({Path(frame.filename).name}:{frame.lineno})"
    return out


def _run(doc: dict, out: Outcome, settings: Settings) -> None:
    text = json.dumps(doc)
    scenario = scenario_from_json(text)
    if scenario.requests:
        _check_plan(scenario, plan_answer(scenario), out)
    run = simulate(scenario, settings)
    out.cycles, out.slowest = run.cycles, run.slowest
    events = [e.to_json() for e in run.events]
    monitor = Monitor(doc)
    hits = monitor.feed(events)
    out.module_seconds = monitor.module_seconds
    if hits:
        out.collision = str(hits[0])
    verdict = validate(scenario, list(enumerate(events, start=1)), complete=True)
    if not verdict.valid:
        out.problems.append(f"validate: {verdict}")
    last = run.events[-1]
    if not isinstance(last, Quiesce):
        out.problems.append("the trace does not end with a Quiesce")
        return
    waiting = dict(last.waiting)
    finished = {e.request for e in run.events if isinstance(e, (Reject, Cancel))}
    finished |= {rid for rid, e in run.requests.items() if e.status.value == "done"}
    for rid in run.requests:
        if rid not in finished and not waiting.get(rid):
            out.problems.append(f"request {rid} is neither done, rejected nor waiting with a reason")


def _check_plan(scenario, answer: dict, out: Outcome) -> None:
    path = answer.get("path")
    if path is None:
        if not answer.get("reason"):
            out.problems.append("plan: no path and no reason")
        return
    request = scenario.requests[0]
    module = scenario.module(request.module)
    if tuple(path[0]) != module.at or tuple(path[-1]) != request.to:
        out.problems.append(f"plan: the path runs {path[0]} -> {path[-1]}, "
                            f"not {list(module.at)} -> {list(request.to)} exactly")
    if len(path) > 4:
        out.problems.append(f"plan: {len(path) - 1} segments")


def soak(seconds: float, seed: int = 1, worlds: int | None = None, out_dir: Path | None = None,
         progress: Callable[[Report], None] | None = None, policies: tuple[str, ...] = tuple(POLICIES),
         **shape) -> Report:
    """Check worlds seed, seed + 1, ... until the time budget (or ``worlds``)
    is spent; the worlds take turns among ``policies`` (names in POLICIES)."""
    report = Report()
    deadline = time.monotonic() + seconds
    k = seed
    while (worlds is None or report.worlds < worlds) and (worlds is not None or time.monotonic() < deadline):
        doc = world(RandomSource(k), **shape)
        policy = policies[(k - seed) % len(policies)]
        got = check(doc, POLICIES[policy])
        report.worlds += 1
        report.requests += got.requests
        report.module_seconds += got.module_seconds
        report.cycles += got.cycles
        if got.slowest > report.slowest:
            report.slowest, report.slowest_seed = got.slowest, k
        found = ([("collision", got.collision)] if got.collision else []) + \
                ([("crash", got.crash)] if got.crash else []) + [("failure", p) for p in got.problems]
        if got.collision:
            report.collisions += 1
        if got.crash:
            report.crashes += 1
        if found:
            what = f"{policy} policy: " + "; ".join(f"{kind}: {text}" for kind, text in found)
            report.failures.append((k, what))
            if out_dir is not None:
                _write(out_dir, k, doc, what)
        if progress is not None and report.worlds % 100 == 0:
            progress(report)
        k += 1
    return report


def _write(out_dir: Path, seed: int, doc: dict, what: str) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    failing = dict(doc, description=f"soak seed {seed}: {what} (tether schedule, with --realtime for "
                                    f"the realtime policy)"[:2000])
    (out_dir / f"soak-{seed}.json").write_text(json.dumps(failing, indent=1) + "\n", encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tether.runtime.soak",
                                     description="random real-coordinate worlds, run end to end")
    parser.add_argument("--seconds", type=float, default=600.0, help="time budget (default 600)")
    parser.add_argument("--worlds", type=int, default=None, help="a number of worlds instead of a time budget")
    parser.add_argument("--seed", type=int, default=None,
                        help="first world's seed (default: a fresh one, printed, so runs cover new worlds)")
    parser.add_argument("--out", type=Path, default=Path("soak-failures"),
                        help="where failing scenarios are written (default soak-failures/)")
    parser.add_argument("--policy", choices=[*POLICIES, "both"], default="both",
                        help="tether schedule's settings (offline), the daemon's (realtime), or both, world "
                             "by world (default both)")
    args = parser.parse_args(argv)
    if args.seed is None:
        args.seed = random.SystemRandom().randrange(10 ** 9)
    print(f"soak: seeds from {args.seed}" + (f", {args.worlds} worlds" if args.worlds else
                                              f", {args.seconds:g} s"), flush=True)
    began = time.monotonic()

    def progress(r: Report) -> None:
        print(f"[{time.monotonic() - began:6.0f} s] {r}", file=sys.stderr, flush=True)

    policies = tuple(POLICIES) if args.policy == "both" else (args.policy,)
    report = soak(args.seconds, args.seed, args.worlds, args.out, progress, policies)
    print(f"soak: {report}")
    for seed, what in report.failures[:20]:
        print(f"  seed {seed}: {what}")
    if report.failures:
        print(f"soak: {len(report.failures)} failing worlds written to {args.out}/")
    return 1 if report.failures else 0


if __name__ == "__main__":
    sys.exit(main())
