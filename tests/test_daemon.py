"""The daemon for real: `tether run` as its own process on a free loopback port,
talked to over HTTP and WebSocket by the client library and the CLI.

Each test's daemon has its own journal folder; what a test checks is what
a client sees (statuses, reasons, events) and what the journal's trace
says (`tether validate` must accept it).
"""

from __future__ import annotations

import asyncio
import json
import os
import random
import signal
import subprocess
import time

import httpx
import pytest

from tether.client import ApiError, AsyncClient, Client, NoDaemon, state
from tether.runtime.daemon.core import Subscriber
from tests.processes import CLI, Daemon

@pytest.fixture()
def daemon(tmp_path):
    d = Daemon(tmp_path / "data")
    yield d
    if d.proc.poll() is None:
        d.stop()


def wait_until(check, timeout=10.0, poll=0.02):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        got = check()
        if got:
            return got
        time.sleep(poll)
    raise AssertionError("timed out")


def settled(url: str):
    """The daemon's state once the cell has come to rest: no module moving
    or committed, and nothing journaled over a look 0.3 s later (a request
    still to be decided is decided within a tick or two, and that is in the
    trace), or None."""
    first = state(url)
    if not all(m.state in ("idle", "waiting") for m in first.modules):
        return None
    time.sleep(0.3)
    again = state(url)
    quiet = again.raw["seq"] == first.raw["seq"] and all(m.state in ("idle", "waiting") for m in again.modules)
    return again if quiet else None


# --- moves -----------------------------------------------------------------------

def test_a_plain_move_with_notify_by_polling_and_by_push(daemon):
    async def scenario():
        async with await AsyncClient.open(daemon.url) as c:
            got = []

            async def listen():
                async for ev in c.events():
                    got.append(ev)
                    if ev["action"] == "Notify":
                        return
            listener = asyncio.ensure_future(listen())
            await asyncio.sleep(0.2)   # the socket is open before the move
            m = await c.move("m1", (300.5, 320.25), ["notify"])
            assert m.status == "queued"   # acknowledged once durable; the next cycle, at once, decides
            await asyncio.wait_for(listener, 10)
            actions = [e["action"] for e in got]
            assert actions[:4] == ["Submit", "Commit", "Start", "Complete"] and actions[-1] == "Notify"
            assert all(isinstance(e["seq"], int) for e in got)
            done = await c.get(m.id)
            assert done.status == "done" and done.finished is not None
            assert done.path[0] == (350.0, 150.0) and done.path[-1] == (300.5, 320.25)
    asyncio.run(scenario())
    with Client(daemon.url) as c:
        m = c.move("m3", (400, 700), ["notify"])
        assert c.wait(m.id).status == "done"
        assert [x.id for x in c.moves(status="done")] == [m.id]
    daemon.trace_validates()


def test_an_immediate_request_is_answered_with_its_verdict(daemon):
    """Other requests are acknowledged queued, once durable, and decided by
    the cycle that follows; an immediate one's answer is its verdict."""
    with Client(daemon.url) as c:
        started = c.move("m3", (400, 700), ["immediate"])
        assert started.status == "moving" and started.path[-1] == (400.0, 700.0)
        refused = c.move("m3", (300, 700), ["immediate"])     # m3 is busy: it cannot start now
        assert refused.status == "rejected" and "busy" in refused.reason
        assert c.wait(started.id).status == "done"
    daemon.trace_validates()


def test_a_move_that_needs_a_cascade_is_searched_off_the_loop_and_served(daemon):
    """m1 to where m4 stands: m4 must make way, and m2 for m4 first (a
    cascade of depth 2, §3.3.1 step 3). The daemon's cycle leaves the search
    to its worker thread; the answer comes back, is confirmed, and commits
    the three moves in post-order for the one request."""
    with Client(daemon.url) as c:
        m = c.move("m1", (850, 720), ["notify"])
        assert c.wait(m.id).status == "done"
    trace = daemon.trace()
    commits = [ev["module"] for ev in trace if ev["action"] == "Commit" and ev["request"] == m.id]
    assert commits == ["m2", "m4", "m1"]
    st = state(daemon.url)
    assert st.stats["search_time"]["count"] >= 1   # searched on the worker, not in a cycle
    assert {x.id: x.at for x in st.modules}["m1"] == (850.0, 720.0)
    daemon.trace_validates()


def test_ownership_across_two_sessions(daemon):
    a, b = Client(daemon.url), Client(daemon.url)
    got = a.move("m1", (350, 250), ["acquire"])
    assert a.wait(got.id).status == "done"
    assert wait_until(lambda: {m.id: m.owner for m in state(daemon.url).modules}["m1"] == a.id)
    waiting = b.move("m1", (500, 300))
    assert waiting.status == "queued" and "owned by" in waiting.waiting_for
    release = b.move("m1", (500, 300), ["release"])
    assert release.status == "rejected" and "neither owns it nor has asked for it" in release.reason
    with pytest.raises(ApiError) as refused:
        b.cancel(got.id)
    assert refused.value.status == 403
    with pytest.raises(ApiError) as refused:
        b.get(got.id)
    assert refused.value.status == 403
    mine = a.move("m1", (400, 250))
    assert a.wait(mine.id).status == "done"
    assert b.get(waiting.id).status == "queued"            # others wait while a owns m1
    rel = a.move("m1", (350, 200), ["release"])
    assert a.wait(rel.id).status == "done"
    assert b.wait(waiting.id).status == "done"              # released: b's request runs
    a.close()
    b.close()
    daemon.trace_validates()


def test_cancel_before_and_after_commit(daemon):
    with Client(daemon.url) as c:
        first = c.move("m2", (700, 300))
        assert wait_until(lambda: c.get(first.id).status == "moving")
        second = c.move("m2", (800, 350))       # m2 is busy: it waits
        assert second.status == "queued"
        assert "busy" in c.get(second.id).waiting_for
        cancelled = c.cancel(second.id)
        assert cancelled.status == "cancelled"
        with pytest.raises(ApiError) as refused:
            c.cancel(first.id)
        assert refused.value.status == 409 and "a committed move cannot be cancelled" in refused.value.message
        assert c.wait(first.id).status == "done"
        assert c.get(second.id).status == "cancelled"           # still queryable, from the journal
    daemon.trace_validates()


def test_an_expired_lease_is_a_leave(tmp_path):
    d = Daemon(tmp_path / "data", "--lease", "1")
    try:
        a, b = Client(d.url), Client(d.url, lease=60)
        got = a.move("m1", (350, 250), ["acquire"])
        a.wait(got.id)
        stuck = a.move("m1", (850, 200), ["non_disturbing"])   # m2 stands there: it waits
        theirs = b.move("m1", (500, 300))                      # m1 is a's: it waits too
        assert stuck.status == "queued" and theirs.status == "queued"
        time.sleep(1.6)                                         # a makes no call: its lease runs out
        assert b.wait(theirs.id).status == "done"               # a's m1 was released
        st = state(d.url)
        assert {m.id: m.owner for m in st.modules}["m1"] is None and st.raw["sessions"] == 1
        with pytest.raises(ApiError) as refused:
            a.get(stuck.id)
        assert refused.value.status == 401
        assert b.get(theirs.id).status == "done"
        d.trace_validates()
        events = [json.loads(ln) for ln in (d.data / "trace.jsonl").read_text().splitlines()]
        assert {"action": "Leave", "process": a.id} == {k: v for k, v in events[[e["action"] for e in events].index("Leave")].items() if k in ("action", "process")}
        assert any(e["action"] == "Cancel" and e["request"] == stuck.id for e in events)
    finally:
        d.stop()


# --- bad input -----------------------------------------------------------------------------

def test_bad_input_answers_4xx_and_changes_nothing(daemon):
    c = Client(daemon.url)
    headers = {"Authorization": f"Bearer {c.token}"}
    before = state(daemon.url).raw["seq"]
    cases = [
        (b'{"module": "m1", "to": [1, 2], "speed": 3}', 400, "speed"),
        (b'{"module": "m1", "to": [1, "x"]}', 400, "to[1]"),
        (b'{"module": "m1", "to": [1, 2, 3]}', 400, "to"),
        (b'{"module": "m1"}', 400, None),
        (b'{"module": 7, "to": [1, 2]}', 400, "module"),
        (b'{"module": "m1", "to": [NaN, 2]}', 400, None),
        (b'not json', 400, None),
        (b'[' * 100000 + b']' * 100000, 413, None),
        (b'{"module": "m1", "to": [1e999, 2]}', 400, None),
    ]
    for body, status, field in cases:
        r = httpx.post(daemon.url + "/v1/moves", content=body, headers=headers)
        assert r.status_code == status, (body[:40], r.status_code, r.text)
        err = r.json()["error"]
        assert err["code"] and err["message"]
        if field is not None:
            assert err.get("field") == field, (body, err)
    assert httpx.post(daemon.url + "/v1/moves", json={"module": "m1", "to": [1, 2]}).status_code == 401
    assert httpx.post(daemon.url + "/v1/moves", json={"module": "m1", "to": [1, 2]},
                      headers={"Authorization": "Bearer nope"}).status_code == 401
    assert httpx.get(daemon.url + "/v1/moves/r999", headers=headers).status_code == 404
    assert httpx.get(daemon.url + "/v1/nowhere").json()["error"]["code"] == "not_found"
    assert httpx.post(daemon.url + "/v1/sessions", json={"lease": -1}).json()["error"]["field"] == "lease"
    assert httpx.delete(daemon.url + "/v1/sessions/sother", headers=headers).status_code == 403
    assert state(daemon.url).raw["seq"] == before          # nothing was recorded
    rejected = c.move("m1", (5000, 5000))                  # legal input, illegal move: judged, not a 4xx
    assert rejected.status == "rejected" and rejected.reason == "destination outside the workspace"
    c.close()


# --- life and death --------------------------------------------------------------------------

def test_sigterm_stops_within_two_seconds_and_closes_websockets_with_1001(daemon):
    import websockets

    async def connect_and_wait():
        c = await AsyncClient.open(daemon.url)
        ws = await websockets.connect(daemon.url.replace("http", "ws") + f"/v1/events?token={c.token}")
        await asyncio.sleep(0.1)
        took = await asyncio.to_thread(daemon.stop)
        with pytest.raises(websockets.ConnectionClosed) as closed:
            await asyncio.wait_for(ws.recv(), 5)
        await c.http.aclose()
        return took, closed.value.rcvd.code
    took, code = asyncio.run(connect_and_wait())
    assert took < 2.0 and code == 1001
    assert daemon.proc.returncode == 0


def test_kill_9_and_restart_lose_nothing(daemon):
    c = Client(daemon.url)
    owned = c.move("m5", (160, 300), ["acquire"])
    c.wait(owned.id)
    moving = c.move("m1", (600, 400))
    assert wait_until(lambda: c.get(moving.id).status == "moving")
    queued = c.move("m1", (400, 200))
    assert queued.status == "queued"
    daemon.stop(signal.SIGKILL)
    daemon.start()                                         # the same journal
    assert c.get(owned.id).status == "done"                # the token still works
    assert c.wait(moving.id).status == "done"              # the motion under way went on and completed
    assert c.wait(queued.id).status == "done"
    st = state(daemon.url)
    assert {m.id: m.owner for m in st.modules}["m5"] == c.id
    assert dict((m.id, m.at) for m in st.modules)["m1"] == (400.0, 200.0)
    c.close()
    daemon.trace_validates()


def test_events_since_replay_what_followed(daemon):
    with Client(daemon.url) as c:
        m = c.move("m2", (800, 300))
        c.wait(m.id)
        seq = state(daemon.url).raw["seq"]
        m2 = c.move("m2", (850, 250))
        c.wait(m2.id)

        async def read():
            async with await AsyncClient.open(daemon.url) as a:
                out = []
                async for ev in a.events(since=seq):
                    out.append(ev)
                    if ev["action"] == "Complete":
                        return out
        got = asyncio.run(asyncio.wait_for(read(), 10))
        assert got[0]["seq"] == seq + 1 and got[0]["action"] == "Submit" and got[0]["request"] == m2.id


def test_a_slow_subscriber_is_dropped_not_waited_for():
    async def fill():
        sub = Subscriber(limit=3)
        for k in range(5):
            sub.offer((k, {}))
        return sub.overflowed, await sub.queue.get()
    assert asyncio.run(fill()) == (True, None)


def test_random_clients_under_load_the_trace_validates(daemon):
    rng = random.Random(5)
    # Leases long enough to outlast the wait below on a loaded machine: an
    # idle session's lease running out is a leave (test_an_expired_lease_is_a_leave).
    clients = [Client(daemon.url, lease=600) for _ in range(4)]
    ids = []
    for k in range(40):
        c = rng.choice(clients)
        module = rng.choice([f"m{i}" for i in range(1, 9)])
        to = (rng.uniform(80, 1120), rng.uniform(80, 820))
        attrs = rng.choice([[], [], ["notify"], ["non_disturbing"], ["immediate"], ["straight_line"]])
        ids.append((c, c.move(module, to, attrs).id))
        time.sleep(rng.uniform(0, 0.05))
    # Quiet: nothing moving or committed; then every request is finished or waits with a reason.
    wait_until(lambda: settled(daemon.url), timeout=60)
    for c, rid in ids:
        m = c.get(rid)
        assert m.final or (m.status == "queued" and m.waiting_for), m
    st = state(daemon.url)
    assert st.incident is None and st.stats["cycles"] > 0
    for c in clients:
        c.close()
    daemon.trace_validates()


# --- the command line against the daemon ------------------------------------------------------

def test_the_cli_moves_a_module_and_shows_it(daemon, tmp_path):
    env = {**os.environ, "HOME": str(tmp_path)}
    out = subprocess.run(CLI + ["move", "m1", "300,300", "--wait", "--url", daemon.url], capture_output=True,
                         text=True, env=env, timeout=60)
    assert out.returncode == 0 and out.stdout.rstrip().endswith("m1 to [300, 300] done"), out.stdout + out.stderr
    out = subprocess.run(CLI + ["status", "--url", daemon.url], capture_output=True, text=True, env=env)
    assert out.returncode == 0
    line = next(ln for ln in out.stdout.splitlines() if ln.startswith("m1 "))
    assert "[300.0, 300.0]" in line and "idle" in line


def test_the_cli_says_plainly_when_no_daemon_answers(tmp_path):
    env = {**os.environ, "HOME": str(tmp_path)}
    out = subprocess.run(CLI + ["status", "--url", "http://127.0.0.1:9"], capture_output=True, text=True, env=env)
    assert out.returncode == 2 and "no tether daemon answers" in out.stderr and "Traceback" not in out.stderr
    with pytest.raises(NoDaemon):
        state("http://127.0.0.1:9")
