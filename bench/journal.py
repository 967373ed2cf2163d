"""The journal's commit: synchronous=NORMAL against FULL, alone and grouped.

The daemon acknowledges a request only once its records are committed
(runtime/daemon/journal.py). Three ways to commit are timed here on this
machine's disk, through the daemon's own :class:`Writer`:

- **NORMAL**: WAL with ``synchronous=NORMAL``, committed inline on the
  event loop (the default): survives a crash of the process.
- **FULL, one at a time**: ``synchronous=FULL``, each batch its own flush:
  survives a power loss, but every acknowledgement waits for the disk.
- **FULL, grouped** (``--durable``): the writer thread commits whatever
  queued up during the last flush in one transaction.

Each writes batches shaped like a step's (three events and a request
record) arriving open-loop at a fixed rate (200/s, about what 16 sessions
at 20 requests/s in all make with the ticks' writes, and 2000/s), and
reports the time from a batch's arrival to its acknowledgement (p50,
p99), batches per commit and throughput, with ratios against NORMAL in
the same process. Wall-clock figures to read, never compared in a test.

    python bench/journal.py [--batches N] [--out bench/results/journal.txt]
"""

from __future__ import annotations

import argparse
import asyncio
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tether.runtime.daemon.journal import Batch, Journal, Writer  # noqa: E402


def _batch(k: int) -> Batch:
    t = k * 0.01
    events = [{"t": t, "action": "Submit", "request": f"r{k}", "process": "s1", "module": "m1", "to": [300.0, 300.0],
               "attributes": []},
              {"t": t, "action": "Commit", "move": f"v{k}", "request": f"r{k}", "module": "m1",
               "path": [[350.0, 150.0], [300.0, 300.0]], "precedence": -1},
              {"t": t, "action": "Start", "move": f"v{k}"}]
    return Batch(events, [(f"r{k}", "s1", {"id": f"r{k}", "status": "done"})])


async def _run(writer: Writer, rate: float, batches: int) -> dict:
    """Open loop: batch k arrives at k / rate; its latency runs from its
    arrival to its acknowledgement, so a loop blocked by a commit delays
    the arrivals behind it and that delay counts."""
    latencies: list[float] = []
    clock = time.perf_counter

    async def one(k: int, due: float) -> None:
        await writer.write(_batch(k))
        latencies.append(clock() - due)
    t0 = clock()
    async with asyncio.TaskGroup() as tg:
        for k in range(batches):
            due = t0 + k / rate
            if due - clock() > 0.002:           # the loop's timers are coarse: sleep, then yield until due
                await asyncio.sleep(due - clock() - 0.002)
            while clock() < due:
                await asyncio.sleep(0)
            tg.create_task(one(k, due))
    took = clock() - t0
    s = sorted(latencies)
    return {"p50": s[len(s) // 2] * 1e3, "p99": s[int(0.99 * (len(s) - 1))] * 1e3,
            "commit_p99": writer.report()["commit_p99_ms"],
            "per_commit": writer.batches / max(1, writer.commits), "rate": len(s) / took}


def measure(mode: str, rate: float, batches: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        journal = Journal(tmp, durable=mode != "NORMAL")
        writer = Writer(journal, grouped=mode == "FULL, grouped")   # else one commit per batch, inline

        async def main() -> dict:
            return await _run(writer, rate, batches)
        try:
            return asyncio.run(main())
        finally:
            writer.close()
            journal.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batches", type=int, default=800)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "journal.txt"))
    args = ap.parse_args()
    lines = ["journal commit, arrival to acknowledgement (open loop; batches of 3 events + 1 request record; "
             f"{args.batches} batches a row; ratios to NORMAL at the same rate):",
             f"{'mode':<22}{'arrivals/s':>11}{'p50 ms':>10}{'p99 ms':>10}{'x p99':>8}{'batches/commit':>16}"
             f"{'batches/s':>12}{'commit p99 ms':>15}"]
    for rate in (200.0, 2000.0):
        base = None
        for mode in ("NORMAL", "FULL, one at a time", "FULL, grouped"):
            r = measure(mode, rate, args.batches)
            base = base or r
            lines.append(f"{mode:<22}{rate:>11.0f}{r['p50']:>10.3f}{r['p99']:>10.3f}{r['p99'] / base['p99']:>8.1f}"
                         f"{r['per_commit']:>16.1f}{r['rate']:>12.0f}{r['commit_p99']:>15.3f}")
    text = "\n".join(lines) + "\n"
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(text)
    print(text, end="")


if __name__ == "__main__":
    main()
