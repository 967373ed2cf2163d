"""kill -9 at random moments: a restart loses nothing that was acknowledged.

Each point runs a random multi-client load against the real daemon (half
the points with the simulator in the daemon's process, half with `tether
sim` as its own process, which keeps moving while the daemon is dead),
kills the daemon with SIGKILL at a random moment, restarts it on the same
journal, and checks what a client was promised: every acknowledged
request is still known, with its session's token; every acquired module
is still owned; no move stays "moving" for ever; and the journal's trace
validates. `make test` runs a few points; `make crash` runs
``TETHER_CRASH_POINTS`` of them (50 by default) and prints the restart
times.
"""

from __future__ import annotations

import os
import random
import signal
import statistics
import time

import pytest

from tether.client import ApiError, Client, state
from tests.processes import Daemon, Simulator
from tests.test_daemon import settled, wait_until

POINTS = int(os.environ.get("TETHER_CRASH_POINTS", "2"))
MODULES = [f"m{i}" for i in range(1, 9)]
RESTARTS: list[float] = []


def _load(rng: random.Random, clients: list[Client], until: float, acked: list) -> None:
    """Requests from random clients until ``until``; each acknowledged one recorded."""
    while time.monotonic() < until:
        c = rng.choice(clients)
        module = rng.choice(MODULES)
        to = (rng.uniform(80, 1120), rng.uniform(80, 820))
        attrs = rng.choice([[], [], ["notify"], ["non_disturbing"], ["acquire"], ["release"], ["straight_line"]])
        try:
            m = c.move(module, to, attrs)
        except ApiError:
            continue      # refused (an owner's module, say): nothing was promised
        acked.append((c, m.id, "acquire" in attrs))
        time.sleep(rng.uniform(0.0, 0.04))


@pytest.mark.parametrize("point", range(POINTS))
def test_kill_9_at_a_random_moment_loses_nothing_acknowledged(tmp_path, point):
    rng = random.Random(1000 + point)
    remote = point % 2 == 1
    sim = Simulator(tmp_path / "sim.sock") if remote else None
    extra = ("--controller", str(sim.socket)) if remote else ()
    d = Daemon(tmp_path / "data", *extra)
    try:
        clients = [Client(d.url, lease=120.0) for _ in range(3)]
        acked: list = []
        _load(rng, clients, time.monotonic() + rng.uniform(0.05, 1.5), acked)
        d.stop(signal.SIGKILL)
        began = time.monotonic()
        d.start()
        RESTARTS.append(time.monotonic() - began)
        for c, rid, _ in acked:                           # the tokens still work, every request is known
            assert c.get(rid).id == rid
        st = wait_until(lambda: settled(d.url), timeout=90)
        assert st.incident is None, st.incident
        for c, rid, _ in acked:
            m = c.get(rid)
            assert m.status != "moving" and m.status != "committed", m   # nothing left moving for ever
            assert m.final or m.waiting_for, m
        expected = {}   # ownership: the last done acquire or release of each module decides
        done = sorted(((x.finished, x.module, x.attributes, c.id) for c in clients for x in c.moves()
                       if x.status == "done"), key=lambda d: d[0])
        for _, module, attributes, sid in done:
            if "acquire" in attributes:
                expected[module] = sid
            elif "release" in attributes:
                expected[module] = None
        owners = {x.id: x.owner for x in st.modules}
        assert {m: owners[m] for m in expected} == expected
        for c in clients:
            c.close()
        d.trace_validates()
    finally:
        if d.proc.poll() is None:
            d.stop()
        if sim is not None:
            sim.stop()


def teardown_module() -> None:
    if RESTARTS and POINTS > 2:
        print(f"\nrestart after kill -9 ({len(RESTARTS)} points): median {statistics.median(RESTARTS) * 1e3:.0f} ms, "
              f"max {max(RESTARTS) * 1e3:.0f} ms (process start to serving)")
