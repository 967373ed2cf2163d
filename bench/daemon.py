"""The daemon under load, over real sockets: latencies, tick lateness, pauses, memory.

The real daemon (``tether run``) runs as its own process on a loopback
port with a fresh journal (SQLite, synchronous=NORMAL unless --durable),
on the demo cell (n = 8) and on a 32-module cell (bench/workloads.py,
written to a scenario file, no requests in it). This process is the
clients: SESSIONS sessions (tether.client.AsyncClient: one HTTP connection
each) and one WebSocket on /v1/events. Requests go to random modules,
each to a random place within 100 mm of the module's home (reachable, a
short move, sometimes in a neighbour's way); they arrive open loop, with
exponential gaps (a Poisson stream), each from a random session.

1. **Latency** (``--load-rate`` requests/s in total for ``--seconds``):
   acknowledge = the HTTP round trip of POST /v1/moves (the daemon runs a
   cycle on arrival and journals it before it answers), on a bare
   keep-alive connection per session (:class:`Wire`; sessions are opened
   with tether.client); commit = from
   sending the POST to the Commit event of that request arriving on the
   WebSocket (or to the acknowledgement, when it says the move is
   committed already); the same two as the daemon's own trace times
   (Submit to Commit). As the baseline in the same process, the round
   trip of GET /v1/ (asks nothing of the engine or the journal) at a
   quarter of the rate, at independent random times on a connection of
   its own: the acknowledgement is also given as a ratio to it. Tick lateness, decision (engine) time, step time
   and garbage-collector pauses are the daemon's own, read from GET
   /v1/state (``stats``: its last 4096 ticks); the longest pause is the
   longest of those.
2. **Memory** (``--requests`` requests at up to ``--rate`` requests/s,
   at most ``--outstanding`` unfinished at once, so that the cell's queues
   stay bounded and what grows is what the daemon keeps per request served):
   the daemon's resident set (VmRSS in /proc/<pid>/status) every tenth of
   the run, against the requests served. 10^5 requests: ``--requests 100000``.

Percentiles are over every request of the phase. The clients share the
machine with the daemon: an acknowledgement includes this process's own
HTTP and JSON work. Wall-clock figures to read, never pass/fail.

Run: .venv/bin/python bench/daemon.py [--sizes 8,32] [--sessions 16] [--load-rate 20] [--seconds 60]
     [--requests 2000] [--rate 200] [--outstanding 64] [--durable] [--uvloop] [--seed 1] [--out FILE]
Writes bench/results/daemon.txt.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import httpx  # noqa: E402

from bench.workloads import cell  # noqa: E402
from tether.client import AsyncClient, Move  # noqa: E402
from tether.runtime.cells import demo_world  # noqa: E402

RESULTS = ROOT / "bench" / "results"
TETHER = [sys.executable, "-m", "tether.runtime.cli"]
NEAR = 100.0      # mm: destinations within this of the module's home
MARGIN = 60.0     # mm: destinations stay this far inside the platen


def world(n: int, seed: int) -> dict:
    if n == 8:
        return demo_world()
    doc = cell(n, seed, moving_share=0.0)
    doc.pop("requests", None)
    doc["name"] = f"{n}-module cell (bench/workloads.py, seed {seed})"
    return doc


class Daemon:
    """``tether run`` as a child process on a free loopback port."""

    def __init__(self, scenario: Path, data: Path, durable: bool, uvloop: bool = False) -> None:
        args = TETHER + ["run", "--port", "0", "--data", str(data), "--scenario", str(scenario)]
        args += (["--durable"] if durable else []) + (["--uvloop"] if uvloop else [])
        self.proc = subprocess.Popen(args, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline()
        if not line.startswith("tether: serving "):
            raise SystemExit(f"the daemon did not start: {line}{self.proc.stderr.read()}")
        self.url = line.split()[2].rstrip("/")

    def rss_mb(self) -> float:
        for line in Path(f"/proc/{self.proc.pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
        return math.nan

    def stop(self) -> None:
        self.proc.send_signal(signal.SIGTERM)
        try:
            self.proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


@dataclass
class Request:
    sent: float                       # time.perf_counter() when the POST went out
    acked: float | None = None
    rid: str | None = None
    committed: float | None = None    # seen committed (WebSocket event or acknowledgement)
    done: bool = False


@dataclass
class Watch:
    """What the WebSocket and the acknowledgements told, by request id."""

    requests: list[Request] = field(default_factory=list)
    by_id: dict[str, Request] = field(default_factory=dict)
    commit_seen: dict[str, float] = field(default_factory=dict)   # Commit events not yet matched to a request
    submit_t: dict[str, float] = field(default_factory=dict)      # the daemon's times
    commit_t: dict[str, float] = field(default_factory=dict)
    ended: set[str] = field(default_factory=set)                  # finished before their acknowledgement came
    finished: int = 0
    finish: asyncio.Event = field(default_factory=asyncio.Event)
    refused: int = 0
    floor: list[float] = field(default_factory=list)             # round trips of GET /v1/
    waited: int = 0                                               # calls that found their connection busy

    def event(self, ev: dict, at: float) -> None:
        action, rid = ev.get("action"), ev.get("request")
        if action == "Submit":
            self.submit_t[rid] = ev["t"]
        elif action == "Commit" and rid not in self.commit_t:   # a cascade's Commits share one time
            self.commit_t[rid] = ev["t"]
            r = self.by_id.get(rid)
            if r is None:
                self.commit_seen[rid] = at
            elif r.committed is None:
                r.committed = at
        elif action in ("Notify", "Reject", "Cancel"):   # every request here asks to be notified
            r = self.by_id.get(rid)
            if r is None:
                self.ended.add(rid)
            else:
                self._end(r)

    def _end(self, r: Request) -> None:
        if not r.done:
            r.done = True
            self.finished += 1
            self.finish.set()

    def acked(self, r: Request, move) -> None:
        r.acked = time.perf_counter()
        r.rid = move.id
        self.by_id[move.id] = r
        seen = self.commit_seen.pop(move.id, None)
        if seen is not None:
            r.committed = seen
        elif move.status in ("committed", "moving", "done"):
            r.committed = r.acked
        if move.status in ("done", "rejected", "cancelled") or move.id in self.ended:
            self.ended.discard(move.id)
            self._end(r)


class Wire:
    """One keep-alive HTTP/1.1 connection, written out by hand: the measuring
    instrument must cost far less than what it measures (httpx's asyncio
    client adds milliseconds a call on this machine once its CPUs are busy:
    a GET /v1/ took 0.5 ms p50 from a bare socket in another process, 5.6 ms
    through httpx in this one, under the same load). One call at a time per
    connection (HTTP/1.1 without pipelining); a call that finds it busy
    waits, and the wait is not counted in the round trip."""

    def __init__(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter, host: str, token: str) -> None:
        self.reader, self.writer, self.host, self.token = reader, writer, host, token
        self.lock = asyncio.Lock()
        self.waited = 0

    @classmethod
    async def open(cls, url: str, token: str) -> Wire:
        host, port = url.removeprefix("http://").split(":")
        reader, writer = await asyncio.open_connection(host, int(port))
        return cls(reader, writer, f"{host}:{port}", token)

    async def call(self, method: str, path: str, body: dict | None = None) -> tuple[int, dict, float]:
        """(status, the JSON answer, the round trip in s: request written to answer read)."""
        data = json.dumps(body).encode() if body is not None else b""
        head = (f"{method} {path} HTTP/1.1\r\nHost: {self.host}\r\nAuthorization: Bearer {self.token}\r\n"
                f"Content-Type: application/json\r\nContent-Length: {len(data)}\r\n\r\n").encode()
        if self.lock.locked():
            self.waited += 1
        async with self.lock:
            t0 = time.perf_counter()
            self.writer.write(head + data)
            header = await self.reader.readuntil(b"\r\n\r\n")
            lines = header.decode("latin-1").split("\r\n")
            status = int(lines[0].split()[1])
            length = next(int(line.split(":", 1)[1]) for line in lines[1:] if line.lower().startswith("content-length:"))
            doc = json.loads(await self.reader.readexactly(length))
            return status, doc, time.perf_counter() - t0

    async def close(self) -> None:
        self.writer.close()
        await self.writer.wait_closed()


def pct(xs: list[float], p: float) -> float:
    if not xs:
        return math.nan
    xs = sorted(xs)
    return xs[min(len(xs) - 1, max(0, int(math.ceil(p / 100 * len(xs))) - 1))]


async def listen(url: str, token: str, watch: Watch, ready: asyncio.Event) -> None:
    import websockets
    ws_url = url.replace("http://", "ws://") + f"/v1/events?token={token}"
    async with websockets.connect(ws_url, max_size=2 ** 22) as ws:
        ready.set()
        async for text in ws:
            watch.event(json.loads(text), time.perf_counter())


async def drive(url: str, doc: dict, sessions: list[Wire], watch: Watch, rate: float, count: int | None,
                seconds: float | None, outstanding: int | None, rng: random.Random, on_sent=None) -> float:
    """Send requests open loop at ``rate``/s (exponential gaps) until ``count``
    are sent or ``seconds`` have passed; at most ``outstanding`` unfinished
    (None: no bound). Returns the seconds it took to send them."""
    homes = [(m["id"], m["at"]) for m in doc["modules"]]
    w, h = doc["workspace"]["width"], doc["workspace"]["height"]
    began = time.perf_counter()
    nxt = began
    sent = 0

    async def one(c: Wire, module: str, to: tuple[float, float]) -> None:
        r = Request(time.perf_counter())
        watch.requests.append(r)
        status, doc, took = await c.call("POST", "/v1/moves", {"module": module, "to": list(to),
                                                              "attributes": ["notify"]})
        if status >= 400:
            watch.refused += 1
            return
        r.sent = time.perf_counter() - took   # the round trip only: not a wait for the connection
        watch.acked(r, Move.of(doc))

    async def probes(c: Wire, rate: float, until: asyncio.Event) -> None:
        """The floor: the round trip of a call that asks nothing of the engine
        or the journal, on a connection of its own, at times of its own (a
        Poisson stream independent of the requests', so that it does not
        wait behind the very request it is sent with)."""
        prng = random.Random(rng.random())
        while not until.is_set():
            try:
                await asyncio.wait_for(until.wait(), prng.expovariate(rate))
            except TimeoutError:
                status, _, took = await c.call("GET", "/v1/")
                if status == 200:
                    watch.floor.append(took)

    stop_probes = asyncio.Event()
    floor = await Wire.open(url, sessions[0].token)
    async with asyncio.TaskGroup() as tg:
        tg.create_task(probes(floor, rate / 4, stop_probes))
        while (count is None or sent < count) and (seconds is None or nxt - began < seconds):
            while outstanding is not None and sent - watch.finished - watch.refused >= outstanding:
                watch.finish.clear()
                await watch.finish.wait()
            delay = nxt - time.perf_counter()
            if delay > 0:
                await asyncio.sleep(delay)
            mid, (x, y) = homes[rng.randrange(len(homes))]
            to = (min(w - MARGIN, max(MARGIN, x + rng.uniform(-NEAR, NEAR))),
                  min(h - MARGIN, max(MARGIN, y + rng.uniform(-NEAR, NEAR))))
            tg.create_task(one(sessions[rng.randrange(len(sessions))], mid, to))
            sent += 1
            if on_sent is not None:
                on_sent(sent)
            nxt += rng.expovariate(rate)
        stop_probes.set()
    await floor.close()
    return time.perf_counter() - began


async def settle(watch: Watch, timeout: float) -> None:
    """Wait until every request sent has finished (or the timeout)."""
    end = time.perf_counter() + timeout
    while watch.finished + watch.refused < len(watch.requests) and time.perf_counter() < end:
        watch.finish.clear()
        try:
            await asyncio.wait_for(watch.finish.wait(), max(0.01, end - time.perf_counter()))
        except TimeoutError:
            break


async def stats(url: str) -> dict:
    async with httpx.AsyncClient(base_url=url, timeout=10) as http:
        return (await http.get("/v1/state")).json()


def summary(watch: Watch) -> dict:
    acks = [(r.acked - r.sent) for r in watch.requests if r.acked is not None]
    commits = [(r.committed - r.sent) for r in watch.requests if r.committed is not None]
    inner = [watch.commit_t[rid] - watch.submit_t[rid] for rid in watch.by_id
             if rid in watch.commit_t and rid in watch.submit_t]
    return {"sent": len(watch.requests), "acked": len(acks), "committed": len(commits), "refused": watch.refused,
            "ack": acks, "commit": commits, "inner": inner, "floor": watch.floor, "waited": watch.waited}


async def open_sessions(url: str, n: int) -> tuple[list[AsyncClient], list[Wire]]:
    clients = [await AsyncClient.open(url, lease=600) for _ in range(n)]
    return clients, [await Wire.open(url, c.token) for c in clients]


async def close_sessions(clients: list[AsyncClient], wires: list[Wire]) -> None:
    for w in wires:
        await w.close()
    for c in clients:
        await c.close()


async def phase_latency(d: Daemon, doc: dict, args, rng: random.Random) -> tuple[dict, dict, float, float]:
    watch = Watch()
    clients, sessions = await open_sessions(d.url, args.sessions)
    ready = asyncio.Event()
    try:
        async with asyncio.TaskGroup() as tg:
            listener = tg.create_task(listen(d.url, clients[0].token, watch, ready))
            await ready.wait()
            took = await drive(d.url, doc, sessions, watch, args.load_rate, None, args.seconds, None, rng)
            st = await stats(d.url)       # the last 4096 ticks: those of this phase
            await settle(watch, 60)
            listener.cancel()
    finally:
        watch.waited = sum(w.waited for w in sessions)
        await close_sessions(clients, sessions)
    return summary(watch), st, took, d.rss_mb()


async def phase_memory(d: Daemon, doc: dict, args, rng: random.Random) -> tuple[list[tuple[int, int, float]], float]:
    watch = Watch()
    clients, sessions = await open_sessions(d.url, args.sessions)
    ready = asyncio.Event()
    samples: list[tuple[int, int, float]] = [(0, 0, d.rss_mb())]
    every = max(1, args.requests // 10)

    def sample(sent: int) -> None:
        if sent % every == 0:
            samples.append((sent, watch.finished, d.rss_mb()))
    try:
        async with asyncio.TaskGroup() as tg:
            listener = tg.create_task(listen(d.url, clients[0].token, watch, ready))
            await ready.wait()
            took = await drive(d.url, doc, sessions, watch, args.rate, args.requests, None, args.outstanding, rng,
                               sample)
            await settle(watch, 120)
            samples.append((len(watch.requests), watch.finished, d.rss_mb()))
            listener.cancel()
    finally:
        await close_sessions(clients, sessions)
    return samples, len(watch.requests) / took


def ms(x: float) -> str:
    return f"{x * 1e3:8.2f}"


def report_n(n: int, doc: dict, lat: dict, st: dict, took: float, rss: float, mem, mem_rate: float, args) -> list[str]:
    s = st.get("stats", {})
    lines = [f"n = {n} ({doc.get('name', '')}, {doc['workspace']['width']:g} x {doc['workspace']['height']:g} mm), "
             f"{args.sessions} sessions:",
             f"  latency phase: {lat['sent']} requests in {took:.1f} s ({lat['sent'] / took:.1f}/s asked "
             f"{args.load_rate:g}/s), {lat['acked']} acknowledged, {lat['committed']} seen committed, "
             f"{lat['refused']} refused; daemon RSS after it {rss:.1f} MB",
             f"  {'':<44} {'p50 ms':>8} {'p99 ms':>8} {'max ms':>8}"]
    for name, xs in (("request to acknowledge (HTTP round trip)", lat["ack"]),
                     ("  floor: GET /v1/ (no engine, no journal)", lat["floor"]),
                     ("request to commit (Commit on the WebSocket)", lat["commit"]),
                     ("the daemon's Submit to Commit (trace times)", lat["inner"])):
        lines.append(f"  {name:<44} {ms(pct(xs, 50))} {ms(pct(xs, 99))} {ms(max(xs) if xs else math.nan)}")
    lines.append(f"  acknowledge / floor: p50 x{pct(lat['ack'], 50) / pct(lat['floor'], 50):.2f}, "
                 f"p99 x{pct(lat['ack'], 99) / pct(lat['floor'], 99):.2f}; {lat['waited']} calls found their "
                 "session's connection busy (their wait is not counted)")
    for key, name in (("acknowledge_time", "the daemon's own part of an acknowledgement"),
                      ("tick_lateness", "tick lateness"), ("decision_time", "decision time (engine, per step)"),
                      ("step_time", "step time (controller, engine, journal)"),
                      ("monitor_time", "the monitor's look (a turn of its own)"),
                      ("search_time", "displacement searches (worker thread)"),
                      ("gc_pauses", "garbage-collector pauses")):
        v = s.get(key)
        if v is None:
            lines.append(f"  {name:<44} (not reported by this daemon)")
        elif not v.get("count"):
            lines.append(f"  {name:<44} {'none':>8}")
        else:
            lines.append(f"  {name:<44} {v['p50_ms']:8.2f} {v['p99_ms']:8.2f} {v['max_ms']:8.2f}   "
                         f"({v['count']} samples)")
    longest = max((s[k]["max_ms"] for k in ("tick_lateness", "gc_pauses") if s.get(k, {}).get("count")),
                  default=math.nan)
    lines.append(f"  longest pause (the longest tick lateness or collection): {longest:.2f} ms")
    lines.append(f"  memory phase: {mem[-1][0]} requests at up to {args.rate:g}/s ({mem_rate:.1f}/s sent), "
                 f"at most {args.outstanding} unfinished; the daemon's resident set against requests:")
    lines.append(f"  {'sent':>9} {'finished':>9} {'RSS MB':>8} {'MB per 1000 finished since the row before':>43}")
    prev = None
    for sent, done, mb in mem:
        slope = (mb - prev[2]) / (done - prev[1]) * 1000 if prev is not None and done > prev[1] else math.nan
        lines.append(f"  {sent:>9} {done:>9} {mb:>8.1f} {slope:>43.2f}")
        prev = (sent, done, mb)
    half = next((row for row in mem if row[1] >= mem[-1][1] / 2), mem[0])
    if mem[-1][1] > half[1]:
        lines.append(f"  second half of the run: {(mem[-1][2] - half[2]) / (mem[-1][1] - half[1]) * 1000:+.2f} MB "
                     "per 1000 requests finished")
    return lines


async def bench_n(n: int, args) -> list[str]:
    rng = random.Random(args.seed * 1000 + n)
    doc = world(n, args.seed)
    with tempfile.TemporaryDirectory(prefix="tether-bench-") as tmp:
        scenario = Path(tmp) / "world.json"
        scenario.write_text(json.dumps(doc))
        d = Daemon(scenario, Path(tmp) / "data", args.durable, args.uvloop)
        try:
            lat, st, took, rss = await phase_latency(d, doc, args, rng)
            mem, mem_rate = await phase_memory(d, doc, args, rng)
        finally:
            d.stop()
    return report_n(n, doc, lat, st, took, rss, mem, mem_rate, args)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="8,32", help="module counts: 8 (the demo cell) and/or 32 (default 8,32)")
    ap.add_argument("--sessions", type=int, default=16, help="client sessions (default 16)")
    ap.add_argument("--load-rate", type=float, default=20.0, help="latency phase: requests/s in total (default 20)")
    ap.add_argument("--seconds", type=float, default=60.0, help="latency phase: its length in s (default 60)")
    ap.add_argument("--requests", type=int, default=2000, help="memory phase: requests (default 2000)")
    ap.add_argument("--rate", type=float, default=200.0, help="memory phase: requests/s at most (default 200)")
    ap.add_argument("--outstanding", type=int, default=64, help="memory phase: unfinished requests at most (default 64)")
    ap.add_argument("--durable", action="store_true", help="the journal with synchronous=FULL (default NORMAL)")
    ap.add_argument("--uvloop", action="store_true", help="the daemon on uvloop (tether run --uvloop)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", default=str(RESULTS / "daemon.txt"))
    args = ap.parse_args()
    lines = [f"the daemon under load over loopback sockets (tether run, journal synchronous="
             f"{'FULL' if args.durable else 'NORMAL'}; {'uvloop' if args.uvloop else 'stock asyncio loop'}; "
             f"{os.cpu_count()} CPUs shared by the daemon and the clients):"]
    for n in (int(s) for s in args.sizes.split(",")):
        lines += [""] + asyncio.run(bench_n(n, args))
        print("\n".join(lines[-1:]), flush=True)
    report = "\n".join(lines)
    print(report)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(report + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
