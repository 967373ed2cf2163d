"""The simulator as its own process (`tether sim`), the safety monitor's halt, and recovery.

`tether sim` runs on a Unix socket; `tether run --controller SOCKET` drives
it. The modules keep moving while the daemon is stopped or killed; the
restarted daemon asks the simulator where everything is and reconciles
that with its journal. Faults injected into the simulator (a drift, a
stall) make the daemon's independent monitor halt the cell: a Halt event
ends the trace, which `tether validate` still accepts.
"""

from __future__ import annotations

import asyncio
import json
import signal
import subprocess
import time
from pathlib import Path

import pytest

from tether.client import ApiError, Client, state
from tether.model.kinematics import path_time
from tether.model.replay import validate
from tether.model.scenario import load_scenario
from tether.runtime.cells import demo_world
from tether.runtime.daemon.core import Daemon as InProcessDaemon
from tether.runtime.drivers.controller import ControllerError
from tether.runtime.drivers.remote import ask, serve_simulator
from tests.processes import CLI, Daemon, Simulator
from tests.test_daemon import wait_until


@pytest.fixture()
def cell(tmp_path):
    sim = Simulator(tmp_path / "sim.sock")
    d = Daemon(tmp_path / "data", "--controller", str(sim.socket))
    yield sim, d
    if d.proc.poll() is None:
        d.stop()
    sim.stop()


def test_modules_keep_moving_while_the_daemon_restarts(cell):
    sim, daemon = cell
    c = Client(daemon.url)
    m = c.move("m1", (600, 400))
    assert wait_until(lambda: c.get(m.id).status == "moving")   # decided by the cycle after the answer
    daemon.stop(signal.SIGKILL)                              # killed mid-motion
    first = sim.look()["m1"]
    time.sleep(0.3)
    assert sim.look()["m1"] != first                         # the simulator kept it moving
    daemon.start()                                           # same journal, same simulator
    assert c.wait(m.id).status == "done"
    assert dict((x.id, x.at) for x in state(daemon.url).modules)["m1"] == (600.0, 400.0)
    m2 = c.move("m1", (500, 300))                            # and it goes on serving
    assert wait_until(lambda: c.get(m2.id).status == "moving")
    daemon.stop(signal.SIGTERM)                              # a clean stop does not stop the motion either
    wait_until(lambda: sim.look()["m1"] == [500.0, 300.0], timeout=10)   # it finished while no daemon ran
    daemon.start()
    assert c.get(m2.id).status == "done"                     # the lost completion, at its kinematic time
    assert state(daemon.url).raw["controller"].startswith("the simulator at")
    c.close()
    out = daemon.trace_validates()
    assert "halted" not in out


def test_a_second_daemon_cannot_take_the_simulator(cell, tmp_path):
    sim, _ = cell
    other = subprocess.run(CLI + ["run", "--port", "0", "--data", str(tmp_path / "other"), "--controller",
                                  str(sim.socket)], capture_output=True, text=True, timeout=20)
    assert other.returncode == 2 and "in use by another daemon" in other.stderr
    missing = subprocess.run(CLI + ["run", "--port", "0", "--data", str(tmp_path / "x"), "--controller",
                                    str(tmp_path / "nothing.sock")], capture_output=True, text=True, timeout=20)
    assert missing.returncode == 2 and "no simulator answers" in missing.stderr
    assert missing.stderr.count("\n") == 1


def test_a_drifting_module_halts_the_cell(cell):
    sim, daemon = cell
    c = Client(daemon.url)
    moving = c.move("m2", (700, 300))
    assert wait_until(lambda: c.get(moving.id).status == "moving")
    out = subprocess.run(CLI + ["sim", "--socket", str(sim.socket), "--inject", "m5:drift:0,-80"],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    st = wait_until(lambda: (s := state(daemon.url)).incident and s)
    assert "m5" in st.incident["reason"] and "tracking" in st.incident["reason"]
    frozen = sim.look()
    time.sleep(0.2)
    assert sim.look() == frozen                                  # every module stopped, the drift too
    with pytest.raises(ApiError) as refused:
        c.move("m3", (400, 700))
    assert refused.value.status == 409 and refused.value.code == "halted"
    trace = [json.loads(line) for line in
             subprocess.run(CLI + ["trace", "--data", str(daemon.data)], capture_output=True, text=True).stdout.splitlines()]
    assert trace[-1]["action"] == "Halt" and set(trace[-1]["at"]) == {f"m{i}" for i in range(1, 9)}
    assert "ending with the cell halted" in daemon.trace_validates()
    daemon.stop()
    daemon.start()                                               # a restart does not clear an incident
    assert state(daemon.url).incident["reason"] == st.incident["reason"]
    c.close()


def test_a_stalled_module_halts_the_cell(cell):
    sim, daemon = cell
    with Client(daemon.url) as c:
        m = c.move("m3", (400, 450))
        assert wait_until(lambda: c.get(m.id).status == "moving")
        ask(sim.socket, "fault", module="m3", kind="stall")
        st = wait_until(lambda: (s := state(daemon.url)).incident and s)
        assert "m3" in st.incident["reason"]
        assert c.get(m.id).status == "moving"          # it never finished; the cell is stopped
    assert "halted" in daemon.trace_validates()


def test_the_simulator_refuses_bad_requests_plainly(cell):
    sim, _ = cell
    with pytest.raises(ControllerError, match="only a moving module can stall"):
        ask(sim.socket, "fault", module="m4", kind="stall")
    with pytest.raises(ControllerError, match="unknown module"):
        ask(sim.socket, "fault", module="m99", kind="drift", rate=[1, 0])
    with pytest.raises(ControllerError, match="for the daemon's connection only"):
        ask(sim.socket, "execute", module="m4", path=[[850, 720], [850, 600]], profile=[[2000, 400]], start=0)
    bad = subprocess.run(CLI + ["sim", "--socket", str(sim.socket), "--inject", "m4:wobble"],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "MODULE:drift" in bad.stderr


def test_a_durable_daemon_groups_its_commits_and_recovers(tmp_path):
    d = Daemon(tmp_path / "data", "--durable")
    try:
        with Client(d.url) as c:
            moves = [c.move(m, to) for m, to in (("m1", (300, 300)), ("m2", (800, 300)), ("m3", (400, 700)))]
            assert all(c.wait(m.id).status == "done" for m in moves)
            journal = state(d.url).raw["stats"]["journal"]
            assert journal["mode"].startswith("FULL") and journal["commits"] >= 1
            assert journal["batches"] >= journal["commits"]
            d.stop(signal.SIGKILL)
            d.start()
            assert [c.get(m.id).status for m in moves] == ["done"] * 3
        d.trace_validates()
    finally:
        if d.proc.poll() is None:
            d.stop()


# --- recovery, in one process: the exact crash windows -------------------------------------

def _world() -> dict:
    return demo_world()


async def _daemon(tmp_path: Path, socket: Path) -> InProcessDaemon:
    return await InProcessDaemon.open(tmp_path / "data", _world(), controller=socket)


def _with_simulator(tmp_path: Path, body) -> None:
    """Run ``await body(socket, world)`` beside a simulator served in the same loop."""
    async def scenario():
        stop, ready = asyncio.Event(), asyncio.Event()
        socket = tmp_path / "sim.sock"
        world = load_scenario(_world())
        async with asyncio.TaskGroup() as tg:
            tg.create_task(serve_simulator(socket, {m.id: m.at for m in world.modules}, stop,
                                           ready=lambda p: ready.set()))
            await ready.wait()
            try:
                await body(socket, world)
            finally:
                stop.set()
    asyncio.run(scenario())


def test_recovery_feeds_a_completion_lost_in_the_crash_and_resends_a_lost_path(tmp_path):
    """Two windows a kill -9 can hit: after the controller handed over a
    completion but before the journal recorded it; after the journal
    recorded a Start but before the path reached the controller."""
    async def body(socket, world):
        first = await _daemon(tmp_path, socket)
        s, _ = await first.new_session()
        m = await first.submit(s, "m1", (350.0, 300.0), ())
        assert m["status"] == "queued"                 # acknowledged once durable; the next cycle decides
        await first.cycle()
        m = first.move(s, m["id"])
        assert m["status"] == "moving"
        await asyncio.sleep(path_time(world.profile, m["path"]) + 0.05)
        report = await first.driver.sync()            # the completion is handed over ...
        assert [c.module_id for c in report.completed] == ["m1"]
        await first.driver.close()                     # ... and the daemon dies before recording it
        first.journal.close()

        second = await _daemon(tmp_path, socket)
        assert second.incident is None
        assert second.move(s, m["id"])["status"] == "done"
        # a Start journaled whose path never reached the controller: the recorded start is kept
        lost = second.driver.execute

        async def dropped(*args, **kw):               # the path is lost on the way
            return None
        second.driver.execute = dropped
        m2 = await second.submit(s, "m2", (850.0, 350.0), ())
        await second.cycle()
        m2 = second.move(s, m2["id"])
        assert m2["status"] == "moving"
        second.driver.execute = lost
        await second.driver.close()
        second.journal.close()

        third = await _daemon(tmp_path, socket)
        assert third.incident is None
        for _ in range(200):
            await third.cycle()
            if third.move(s, m2["id"])["status"] == "done":
                break
            await asyncio.sleep(0.02)
        assert third.move(s, m2["id"])["status"] == "done"
        assert third.move(s, m2["id"])["finished"] == pytest.approx(m2["started"] + path_time(world.profile, m2["path"]))
        trace = third.journal.events()
        await third.close()
        verdict = validate(world, trace)
        assert verdict.valid, str(verdict)
    _with_simulator(tmp_path, body)


def test_recovery_halts_when_the_controller_disagrees_with_the_journal(tmp_path):
    async def body(socket, world):
        first = await _daemon(tmp_path, socket)
        await first.driver.close()
        first.journal.close()
        await asyncio.to_thread(ask, socket, "fault", module="m7", kind="drift", rate=[-500.0, 0.0])  # no daemon looks
        await asyncio.sleep(0.05)
        second = await _daemon(tmp_path, socket)
        assert second.incident is not None and "recovery" in second.incident["reason"]
        assert "m7" in second.incident["reason"]
        trace = second.journal.events()
        await second.close()
        assert trace[-1][1]["action"] == "Halt"
        assert validate(world, trace).halted is not None
    _with_simulator(tmp_path, body)


# --- the monitor's two checks, and the Halt in a trace ----------------------------------------

def test_the_monitor_halts_on_overlapping_shadows_and_on_tracking(tmp_path):
    from tether.runtime.drivers.controller import Report

    async def scenario():
        d = await InProcessDaemon.open(tmp_path / "data", _world())
        here = dict(d.report.positions)
        check = lambda r: d._check(r, d._expected(r))   # noqa: E731  (the tick's two halves)
        assert check(d.report) is None
        touching = Report(d.report.t, {**here, "m2": (here["m1"][0] + 60.0, here["m1"][1])}, {}, ())
        assert "shadows of m1 and m2 overlap" in check(touching)   # a square of 110 mm, 60 mm apart
        off = Report(d.report.t, {**here, "m4": (here["m4"][0], here["m4"][1] - 2.5)}, {}, ())
        assert "m4 is 2.50 mm from where" in check(off)
        near = Report(d.report.t, {**here, "m4": (here["m4"][0], here["m4"][1] - 1.5)}, {}, ())
        assert check(near) is None                                  # within the tracking limit
        await d.close()
    asyncio.run(scenario())


def test_a_halt_ends_a_trace_and_must_place_every_module():
    world = load_scenario(_world())
    at = {m.id: list(m.at) for m in world.modules}
    halt = {"t": 1.0, "action": "Halt", "reason": "drill", "at": at}
    assert validate(world, [(1, halt)]).halted == "t=1.000: drill"
    partial = {**halt, "at": {k: v for k, v in at.items() if k != "m3"}}
    assert "missing m3" in str(validate(world, [(1, partial)]))
    after = {"t": 2.0, "action": "Leave", "process": "p1"}
    assert "event after the Halt" in str(validate(world, [(1, halt), (2, after)]))


def test_a_new_journal_takes_its_places_from_the_simulator(tmp_path):
    """The daemon's world is where the simulator's modules are; given again
    on a restart, the same scenario is still the journal's world."""
    sim = Simulator(tmp_path / "sim.sock")
    scenario = tmp_path / "cell.json"
    scenario.write_text(json.dumps(demo_world()))
    first = Daemon(tmp_path / "one", "--controller", str(sim.socket), "--scenario", str(scenario))
    try:
        with Client(first.url) as c:
            assert c.wait(c.move("m1", (500, 300)).id).status == "done"
        first.stop()
        second = Daemon(tmp_path / "two", "--controller", str(sim.socket), "--scenario", str(scenario))
        assert dict((m.id, m.at) for m in state(second.url).modules)["m1"] == (500.0, 300.0)
        second.stop()
        second.start()                                 # the same scenario again: the same world
        assert state(second.url).incident is None
        second.stop()
        second.trace_validates()
    finally:
        for d in (first, locals().get("second")):
            if d is not None and d.proc.poll() is None:
                d.stop()
        sim.stop()


def test_the_daemons_steps_make_no_cyclic_garbage(tmp_path):
    """The daemon serves with the collector off (runtime/daemon/main.py):
    that is safe only while its steps leave nothing for it to find."""
    import gc
    import random

    from tether.runtime.clock import ManualClock

    async def scenario():
        d = await InProcessDaemon.open(tmp_path / "data", _world())
        clock = ManualClock(d.clock.now())
        d.clock = d.driver.clock = d.driver.sim._clock = clock   # simulated time: fast and deterministic
        sessions = [(await d.new_session(3600.0))[0] for _ in range(4)]
        rng = random.Random(3)
        ids = [m.id for m in d.world.modules]
        gc.collect()
        gc.disable()
        gc.set_debug(gc.DEBUG_SAVEALL)
        try:
            for _ in range(1500):
                if len(d.engine.requests) < 16:
                    s = rng.choice(sessions)
                    m = await d.submit(s, rng.choice(ids), (rng.uniform(80, 1120), rng.uniform(80, 820)),
                                       tuple(rng.choice([[], ["notify"], ["acquire"], ["release"]])))
                    if m["status"] == "queued" and rng.random() < 0.2:
                        await d.cancel(s, m["id"])
                clock.advance(0.01)
                await d.cycle()
            d.state()
            gc.collect()
            found = list(gc.garbage)
        finally:
            gc.set_debug(0)
            gc.garbage.clear()
            gc.enable()
        await d.close()
        assert d.stats.cycles > 1000
        assert not found, sorted({type(o).__name__ for o in found})
    asyncio.run(scenario())
