"""The daemon's core: sessions, the engine, the controller, the journal, the monitor.

Theory of operation. The daemon is the one process that talks to the
controller. It is a thin shell around the model's engine
(tether.model.engine): every rule is the engine's; the daemon feeds it what
happened and carries out what it decides.

- **Sessions** are the paper's processes: the engine's ``process`` is the
  session's id. A session holds a bearer token (only its SHA-256 hash is
  kept) and a lease, renewed by every call; an expired lease, like
  ``DELETE /v1/sessions/{id}``, is the spec's LeaveProcess.
- **A step** (:meth:`Daemon._step`) is one turn of the engine, under one
  lock: one look at the controller (:class:`~tether.runtime.drivers.
  controller.Report`: the motions that ended, fed to the engine at their
  kinematic times, and every position), then what arrived (a request, a
  cancel, a departure: at the report's instant), then the engine's cycle
  at the same instant. Its records go to the journal; once they are
  committed (the lock released meanwhile, so that commits can be
  grouped), the events are published to the WebSocket subscribers and the
  controller gets the paths to execute: nothing reaches the hardware that
  the journal does not hold. A step runs on the periodic tick, on every
  arrival and when the engine says it needs one.
- **Acknowledged once durable, decided at once after.** A request is
  answered as soon as its Submit is committed to the journal, ``queued``;
  the cycle that decides it is the control loop's next, which the answer
  wakes at once (:attr:`Daemon.nudged`), and its Commit (or Reject) reaches
  the client on the WebSocket and by polling a millisecond or two later.
  A request that awaits a verdict is the exception (an immediate one:
  started now or rejected; an illegal one: rejected): its answer is its
  verdict, so its step runs the cycle before answering.
- **The monitor** checks the report of every tick's step, sharing no code
  with the contour kernel: no two shadows overlap at the controller's positions, and every
  module is where its recorded motion says (tracking). Where the record
  puts each module is read in the step; the comparison follows in a turn
  of the loop of its own, so that a request arriving meanwhile waits for
  half a tick's work, not all of it. On a violation the
  daemon *halts*: every module stopped, a ``Halt`` event journaled, new
  moves refused (409), the incident reported in ``/v1/state``.
- **The journal** holds the trace and the records; a request is
  acknowledged only once they are committed. After a restart the trace is
  replayed through the model's replay, which hands back the engine in the
  state the trace left it, and the daemon reconciles it with what the
  controller reports: motions under way go on, a completion lost in the
  crash is fed at its kinematic time, a path that never reached the
  controller is sent with its recorded start; anything else halts the cell.

- **Searches off the loop.** The engine runs with the realtime settings
  (tether.model.engine.REALTIME): a control cycle leaves every
  displacement search (§3.3.1 step 3, up to tens of milliseconds) to the
  daemon and asks at most two questions afresh and one commit per cycle,
  so a cycle's compute stays bounded whatever the backlog.
  :meth:`Daemon.search` runs the searches one at a time on a worker thread
  with a geometry of its own (the model's search is a pure function of the
  state it was asked in) and hands each answer back to the engine, which
  uses it only once it is confirmed for the world of the moment; a request
  waits meanwhile ("looking for modules to displace").

Everything else runs on the event loop's thread; the lock keeps the engine
and the conversation with the controller one step at a time.
"""

from __future__ import annotations

import asyncio
import gc
import hashlib
import hmac
import json
import secrets
import time
from collections import deque
from concurrent.futures import ThreadPoolExecutor
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from tether.model.engine import REALTIME, Engine, EngineError, Output
from tether.model.geometry import ContourGeometry
from tether.model.search import search
from tether.model.errors import TetherError
from tether.model.kinematics import path_time
from tether.model.replay import resume
from tether.model.scenario import load_scenario
from tether.model.scheduler import RequestRecord, Status
from tether.model.world import Request, Scenario
from tether.model.tolerance import same_point, same_time
from tether.runtime.clock import Clock, EpochClock
from tether.runtime.daemon.journal import Batch, Journal, JournalError, SessionRow, Writer
from tether.runtime.drivers.controller import ControllerError, Driver, Report
from tether.runtime.drivers.local import LocalDriver
from tether.runtime.drivers.remote import RemoteDriver
from tether.runtime.monitor import TRACKING, Body, collisions, tracking_errors

DEFAULT_LEASE = 30.0      # s a session lives without a call
SUBSCRIBER_QUEUE = 2048   # events a WebSocket client may fall behind before it is dropped


class ApiError(TetherError):
    """A request the API refuses: an HTTP status, a code, a message, maybe the field."""

    def __init__(self, status: int, code: str, message: str, field: str | None = None) -> None:
        super().__init__(message)
        self.status, self.code, self.message, self.field = status, code, message, field

    def body(self) -> dict:
        err = {"code": self.code, "message": self.message}
        if self.field is not None:
            err["field"] = self.field
        return {"error": err}


@dataclass
class Session:
    id: str
    token_hash: str
    created: float
    lease_until: float
    left_at: float | None = None
    lease: float = DEFAULT_LEASE     # s; renewed to now + lease by every call

    def row(self) -> SessionRow:
        return SessionRow(self.id, self.token_hash, self.created, self.lease_until, self.left_at, self.lease)


def _hash(token: str) -> str:
    return hashlib.sha256(token.encode()).hexdigest()


class Subscriber:
    """One WebSocket client's bounded queue of events; dropped when it overflows."""

    def __init__(self, limit: int = SUBSCRIBER_QUEUE) -> None:
        self.queue: asyncio.Queue = asyncio.Queue(maxsize=limit)
        self.overflowed = False

    def offer(self, item: tuple[int, dict]) -> None:
        if self.overflowed:
            return
        try:
            self.queue.put_nowait(item)
        except asyncio.QueueFull:   # the client stopped reading
            self.overflowed = True
            self.queue = asyncio.Queue(maxsize=1)
            self.queue.put_nowait(None)   # wakes its sender, which closes the socket


class Stats:
    """Tick lateness and decision (control-cycle compute) times, last few thousand."""

    def __init__(self, keep: int = 4096) -> None:
        self.lateness: deque[float] = deque(maxlen=keep)
        self.decisions: deque[float] = deque(maxlen=keep)   # the engine's compute per step
        self.steps: deque[float] = deque(maxlen=keep)       # a whole step: controller, engine, journal
        self.gc_pauses: deque[float] = deque(maxlen=keep)   # collections while serving (gc.callbacks)
        self.searches: deque[float] = deque(maxlen=keep)    # displacement searches on the worker thread
        self.acks: deque[float] = deque(maxlen=keep)        # POST /v1/moves: request read to answer made
        self.checks: deque[float] = deque(maxlen=keep)      # the monitor's comparison, a turn of its own per tick
        self.gc = [{"generation": g, "count": 0, "max_ms": 0.0, "total_ms": 0.0, "collected": 0} for g in range(3)]
        self.cycles = 0

    def collections(self, generation: int, took: float, collected: int) -> None:
        """One collection, by generation, since start (the window above forgets)."""
        g = self.gc[generation]
        g["count"] += 1
        g["max_ms"] = max(g["max_ms"], took * 1e3)
        g["total_ms"] += took * 1e3
        g["collected"] += collected

    @staticmethod
    def _summary(xs) -> dict:
        if not xs:
            return {"count": 0}
        s = sorted(xs)
        pick = lambda q: s[min(len(s) - 1, int(q * (len(s) - 1)))]
        return {"count": len(s), "p50_ms": pick(0.5) * 1e3, "p99_ms": pick(0.99) * 1e3, "max_ms": s[-1] * 1e3}

    def report(self) -> dict:
        return {"cycles": self.cycles, "tick_lateness": self._summary(self.lateness),
                "decision_time": self._summary(self.decisions), "step_time": self._summary(self.steps),
                "gc_pauses": self._summary(self.gc_pauses), "gc_by_generation": self.gc,
                "search_time": self._summary(self.searches), "acknowledge_time": self._summary(self.acks),
                "monitor_time": self._summary(self.checks)}


class Daemon:
    """The workcell's controller: see the module docstring."""

    def __init__(self, world: Scenario, world_doc: dict, journal: Journal, writer: Writer, clock: Clock,
                 driver: Driver, engine: Engine, lease: float = DEFAULT_LEASE,
                 perf: Callable[[], float] = time.perf_counter) -> None:
        self.world, self.world_doc = world, world_doc
        self.journal, self.writer, self.clock, self.driver, self.engine = journal, writer, clock, driver, engine
        engine.settings = REALTIME                  # decisions from here on: a bounded cycle, searches off the loop
        self.searching = asyncio.Event()            # the engine has asked for searches
        self.nudged = asyncio.Event()               # a request waits for a cycle to decide it: run one now
        self.search_geometry = ContourGeometry.of(world)   # the worker's own: a geometry's memo is not shared
        self.lease = lease
        self.perf = perf
        self.lock = asyncio.Lock()                  # one step at a time: the engine and the controller's conversation
        self.sessions: dict[str, Session] = {}
        self.progress: dict[str, dict] = {}         # rid -> what the trace says of its own move
        self.owners: dict[str, str] = {}            # rid -> session id, for open requests
        self.unwritten: dict[str, tuple[str, dict]] = {}   # rid -> its last record, until committed
        self.subscribers: set[Subscriber] = set()
        self.stats = Stats()
        self.incident: dict | None = None
        self.wanted: float | None = None            # when the engine wants its next cycle
        self.sent: set[str] = set()                 # moves whose paths the controller has
        self.now = 0.0                              # the last step's instant: the trace's time never goes back
        self.report: Report | None = None           # the controller's last report
        self.shadows: dict = {}                     # the monitor's memo: each module's last shadow
        self.bodies = {m["id"]: Body(tuple(m["size"]), m["cable"], tuple(m.get("tool", [0.0, 0.0])))
                       for m in world_doc["modules"]}
        ws = world_doc["workspace"]
        self.platen = (float(ws["width"]), float(ws["height"]), float(ws.get("clearance", 0.0)))

    # --- opening: a new journal, or recovery from one --------------------------------

    @classmethod
    async def open(cls, data: Path | str, world_doc: dict | None, lease: float = DEFAULT_LEASE,
                   durable: bool = False, controller: Path | str | None = None) -> Daemon:
        """The daemon for the journal in ``data``: a new one for ``world_doc``
        (the world only: a scenario's requests are not submitted), or the
        one the journal records, recovered. A journal of another world is
        refused. ``controller``: the socket of a ``tether sim`` process
        (else the simulator runs in this process)."""
        journal = Journal(data, durable=durable)
        try:
            return await cls._open(journal, world_doc, lease, durable, controller)
        except BaseException:
            journal.close()
            raise

    @classmethod
    async def _open(cls, journal: Journal, world_doc: dict | None, lease: float, durable: bool,
                    controller: Path | str | None) -> Daemon:
        recorded = journal.meta("world")
        if recorded is None:
            if world_doc is None:
                raise JournalError(f"{journal.path} is empty and no world was given")
            doc = _without_requests(world_doc)
            journal.set_meta(origin=repr(time.time()))
        else:
            doc = json.loads(recorded)
            if world_doc is not None and not _same_world(world_doc, doc, placed=controller is not None):
                raise JournalError(f"{journal.path} records another world; start with an empty --data "
                                   "directory, or without --scenario to resume it")
        origin = float(journal.meta("origin"))
        clock = EpochClock(origin)
        remote = None
        if controller is not None:
            remote = await RemoteDriver.connect(controller, origin)
            try:
                ids = sorted(m["id"] for m in doc["modules"])
                if sorted(remote.modules) != ids:
                    raise JournalError(f"the simulator at {controller} has modules {', '.join(sorted(remote.modules))}"
                                       f", the world {', '.join(ids)}")
                if recorded is None:   # a new journal starts from where the controller's modules are
                    doc = await _adopt_positions(doc, remote)
            except BaseException:
                await remote.close()
                raise
        world = load_scenario(json.loads(json.dumps(doc)))   # as a restart will read it back
        if recorded is None:   # only a world that loads is recorded
            journal.set_meta(world=json.dumps(doc))
        events = journal.events()
        verdict, engine = resume(world, [(seq, ev) for seq, ev in events])   # the rules of tether validate
        if not verdict.valid:
            raise JournalError(f"the journal's trace does not replay: {verdict}")
        halt = events[-1][1] if events and events[-1][1]["action"] == "Halt" else None
        if remote is not None:
            driver: Driver = remote
        else:
            rest = halt["at"] if halt else {mid: u.at for mid, u in engine.state.modules.items()}
            driver = LocalDriver(rest, clock)
        daemon = cls(world, doc, journal, Writer(journal, grouped=durable), clock, driver, engine, lease)
        daemon._recover(events)
        if halt is not None:
            daemon.incident = {"t": halt["t"], "reason": halt["reason"]}
            await driver.stop()
            daemon.report = await driver.sync()
        else:
            await daemon._reconcile()
        return daemon

    def _recover(self, events: list[tuple[int, dict]]) -> None:
        """Sessions, owners of open requests and their progress."""
        for row in self.journal.sessions():
            self.sessions[row.id] = Session(row.id, row.token_hash, row.created, row.lease_until, row.left_at, row.lease)
        for rid, e in self.engine.requests.items():
            self.owners[rid] = e.process
        for _, ev in events:
            self._note(ev)
        if events:
            self.now = events[-1][1]["t"]
        now = self.clock.now()
        for s in self.sessions.values():   # a restart is no one's fault: leases start afresh
            if s.left_at is None:
                s.lease_until = max(s.lease_until, now + s.lease)
        self.journal.commit(Batch(sessions=[s.row() for s in self.sessions.values()]))

    async def _reconcile(self) -> None:
        """The journal's motions against the controller's (see the module
        docstring); anything that does not fit halts the cell."""
        async with self.lock:
            report = await self.driver.sync()
            st, profile = self.engine.state, self.world.profile
            ended = {c.module_id: c for c in report.completed if not c.stopped}
            feed, problems = [], []
            for mid, u in st.modules.items():
                mv = self._running(mid)
                pos, run = report.positions[mid], report.running.get(mid)
                if mv is None:
                    if run is not None:
                        problems.append(f"{mid} is executing a path the journal does not know")
                    elif not same_point(pos, u.at):
                        problems.append(f"{mid} is at {_show(pos)}, the journal has it at {_show(u.at)}")
                    continue
                finish = mv.started + path_time(profile, mv.path)
                if run is not None:
                    if len(run.path) == len(mv.path) and all(map(same_point, run.path, mv.path)) \
                            and same_time(run.start, mv.started):
                        self.sent.add(mv.id)
                    else:
                        problems.append(f"{mid} is executing another path than the journal's {mv.id}")
                elif mid in ended and same_point(ended[mid].at, mv.path[-1]):
                    feed.append((ended[mid].t, mid, ended[mid].at))
                elif same_point(pos, mv.path[-1]):     # its completion was lost with the last daemon
                    feed.append((finish, mid, mv.path[-1]))
                elif same_point(pos, mv.path[0]):      # its path never reached the controller
                    await self.driver.execute(mid, list(mv.path), profile, start=mv.started)
                    self.sent.add(mv.id)
                else:
                    problems.append(f"{mid} is at {_show(pos)}, off the path of its move {mv.id}")
            for t, mid, at in sorted(feed):
                self._apply(self.engine.completed(mid, at, t), t)
            self.report = report
        if problems:
            await self.halt("recovery: " + "; ".join(problems))

    # --- sessions --------------------------------------------------------------------

    async def new_session(self, lease: float | None = None) -> tuple[Session, str]:
        token = secrets.token_hex(16)   # 128 bits
        now = self.clock.now()
        lease = self.lease if lease is None else lease
        s = Session("s" + secrets.token_hex(6), _hash(token), now, now + lease, lease=lease)
        self.sessions[s.id] = s
        await self.writer.write(Batch(sessions=[s.row()]))
        return s, token

    def authenticate(self, token: str | None) -> Session:
        if not token:
            raise ApiError(401, "unauthorized", "a session token is required (Authorization: Bearer ...)")
        digest = _hash(token)
        for s in self.sessions.values():
            if hmac.compare_digest(s.token_hash, digest):
                if s.left_at is not None:
                    raise ApiError(401, "session_ended", f"session {s.id} has ended")
                s.lease_until = self.clock.now() + s.lease
                return s
        raise ApiError(401, "unauthorized", "unknown session token")

    async def end_session(self, s: Session) -> None:
        """The session leaves: the spec's LeaveProcess."""
        def leave(now: float) -> None:
            if s.left_at is None:
                s.left_at = now
                self._apply(self.engine.leave(s.id, now), now, sessions=[s.row()])
        if self.incident is not None:   # halted: the session ends, the engine is told nothing more
            if s.left_at is None:
                s.left_at = self.clock.now()
                await self.writer.write(Batch(sessions=[s.row()]))
            return
        await self._step(leave)

    async def expire_leases(self) -> list[str]:
        now = self.clock.now()
        gone = [s for s in self.sessions.values() if s.left_at is None and s.lease_until < now]
        for s in gone:
            await self.end_session(s)
        return [s.id for s in gone]

    # --- moves ---------------------------------------------------------------------------

    async def submit(self, s: Session, module: str, to: tuple[float, float], attributes: tuple[str, ...]) -> dict:
        def arrive(now: float) -> tuple[str, asyncio.Future]:
            out = self.engine.submit(Request(s.id, module, to, attributes), now)
            rid = out.events[0].request
            self.owners[rid] = s.id
            return rid, self._apply(out, now)
        rid, written = await self._step(arrive, decide=False)
        await written   # the Submit is durable: acknowledged (module docstring)
        return self.move(s, rid)

    def move(self, s: Session, rid: str) -> dict:
        e = self.engine.requests.get(rid)
        if e is not None:
            if e.process != s.id:
                raise ApiError(403, "forbidden", f"move {rid} belongs to another session")
            return self._move_object(e)
        found = self.unwritten.get(rid) or self.journal.request(rid)
        if found is None:
            raise ApiError(404, "not_found", f"no move {rid}")
        owner, body = found
        if owner != s.id:
            raise ApiError(403, "forbidden", f"move {rid} belongs to another session")
        return body

    def moves(self, s: Session, status: str | None = None) -> list[dict]:
        done = {b["id"]: b for b in self.journal.requests_of(s.id)}
        done.update({rid: body for rid, (owner, body) in self.unwritten.items() if owner == s.id})
        live = {rid: self._move_object(e) for rid, e in self.engine.requests.items() if e.process == s.id}
        out = list({**done, **live}.values())
        return [m for m in out if status is None or m["status"] == status]

    async def cancel(self, s: Session, rid: str) -> dict:
        def withdraw(now: float) -> None:
            e = self.engine.requests.get(rid)
            if e is None:
                body = self.move(s, rid)   # 404 or 403, else it is finished:
                raise ApiError(409, "finished", f"move {rid} is {body['status']} already")
            if e.process != s.id:
                raise ApiError(403, "forbidden", f"move {rid} belongs to another session")
            try:
                out = self.engine.cancel(rid, s.id, now)
            except EngineError as refused:
                raise ApiError(409, "committed" if e.status in (Status.COMMITTED, Status.MOVING) else "conflict",
                               str(refused)) from None
            self._apply(out, now)
        await self._step(withdraw)
        return self.move(s, rid)

    def _move_object(self, e: RequestRecord) -> dict:
        status = "queued" if e.status is Status.PENDING else e.status.value
        out = {"id": e.id, "module": e.module, "to": list(e.to), "attributes": list(e.names), "status": status}
        out.update(self.progress.get(e.id, {}))
        if e.status is Status.QUEUED:
            reason, blockers = self.engine.state.waiting_reason(e)
            out["waiting_for"] = reason
            out["blockers"] = list(blockers)
        elif e.reason and e.status in (Status.REJECTED, Status.CANCELLED):
            out["reason"] = e.reason
        return out

    # --- the step ------------------------------------------------------------------------

    async def cycle(self) -> None:
        """A control cycle on the tick: a step with nothing arriving."""
        await self._step(None)

    async def _step(self, arrival: Callable[[float], object] | None, decide: bool = True):
        """One step (see the module docstring). ``arrival(now)`` is what
        came in; it may refuse with an ApiError before changing anything.
        ``decide`` False: no cycle in this step unless a request awaits its
        verdict (the control loop is nudged to run one at once). Returns
        what ``arrival`` returned."""
        async with self.lock:
            if self.incident is not None:   # nothing the engine decides follows a Halt in the trace
                if arrival is None:
                    return None
                raise ApiError(409, "halted", f"the cell is halted: {self.incident['reason']}")
            began = self.perf()
            try:
                report = await self.driver.sync()
            except ControllerError as lost:
                hit = f"the controller does not answer: {lost}"
                result, out, written, expected = None, None, None, None
            else:
                now = self._settle(report)
                thought = self.perf()
                result = arrival(now) if arrival is not None else None
                if decide or self.engine.state.inbox:   # a verdict is due (illegal, immediate): now
                    out = self.engine.cycle(now)
                    written = self._apply(out, now)
                else:
                    out, written = Output(), None
                    self.nudged.set()
                self.wanted = self.engine.wake(now)
                if self.engine.asking():
                    self.searching.set()
                self.stats.decisions.append(self.perf() - thought)
                self.stats.cycles += 1
                # The monitor looks on every tick (100 Hz): a step for an
                # arrival, between two ticks, leaves it to the next one, so
                # that an acknowledgement does not wait for it. Where the
                # engine puts every module is read here, with the report;
                # the comparison is a turn of the loop of its own (below),
                # so that a request that came meanwhile is not kept waiting
                # behind the whole of the tick.
                expected = self._expected(report) if arrival is None else None
                hit = None
                self.stats.steps.append(self.perf() - began)
        if out is not None:
            if written is not None:
                await written   # committed before anyone is told or anything moves
            await self._send(out.commands, now)
        if expected is not None:   # a tick whose report came: the monitor's turn
            await asyncio.sleep(0)
            began = self.perf()
            hit = self._check(report, expected)
            self.stats.checks.append(self.perf() - began)
        if hit is not None:
            await self.halt(hit)
        return result

    async def search(self) -> None:
        """Answer the engine's displacement searches, one at a time, on a
        worker thread, for as long as the daemon serves (module docstring).
        A search no longer wanted (its request gone, or asked again in a
        newer world) is skipped; each answer is followed by a cycle that can
        use it."""
        loop = asyncio.get_running_loop()
        pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="tether-search")
        try:
            while True:
                await self.searching.wait()
                self.searching.clear()
                for job in self.engine.searches():
                    if not self.engine.wanted(job):
                        continue
                    began = self.perf()
                    found = await loop.run_in_executor(pool, search, job, self.search_geometry)
                    self.stats.searches.append(self.perf() - began)
                    if self.engine.answer(found):
                        await self.cycle()
        finally:
            pool.shutdown(wait=True, cancel_futures=True)   # a search under way ends in milliseconds

    def _settle(self, report: Report) -> float:
        """The motions that ended, to the engine, each at its kinematic time;
        the step's instant is the report's, so nothing that ended by then is
        missed and the trace's times never go back."""
        for done in sorted(report.completed, key=lambda c: c.t):   # a controller's order need not be time's
            if not done.stopped:
                mv = self.engine.state.modules[done.module_id].move
                self._apply(self.engine.completed(done.module_id, done.at, done.t), done.t)
                self.sent.discard(mv)
        self.report = report
        self.now = max(self.now, report.t)
        return self.now

    async def _send(self, commands, now: float) -> None:
        """The paths to execute, time-stamped with their step's instant."""
        if not commands:
            return
        async with self.lock:
            for cmd in commands:
                if self.incident is not None:   # halted meanwhile: nothing more moves
                    return
                try:
                    await self.driver.execute(cmd.module, list(cmd.path), self.world.profile, start=now)
                except ControllerError as refused:
                    refusal = f"the controller refused the path of {cmd.module}: {refused}"
                    break
                self.sent.add(cmd.move)
            else:
                return
        await self.halt(refusal)

    def _expected(self, report: Report) -> dict:
        """Where the engine's record puts each module at the report's instant
        (a module whose path is not sent yet: not tracked)."""
        st = self.engine.state
        return {mid: st.position(mid, report.t) for mid in st.modules
                if (mv := self._running(mid)) is None or mv.id in self.sent}

    def _check(self, report: Report, expected: dict) -> str | None:
        """The independent monitor on the controller's report: shadows, then tracking."""
        width, height, clearance = self.platen
        hits = collisions(self.bodies, report.positions, width, height, clearance, self.shadows)
        if hits:
            a, b = hits[0]
            return f"the shadows of {a} and {b} overlap at t={report.t:.3f}"
        off = tracking_errors(expected, report.positions, TRACKING)
        if off:
            mid, err = off[0]
            return (f"{mid} is {err:.2f} mm from where its motion puts it at t={report.t:.3f} "
                    f"(tracking limit {TRACKING:g} mm)")
        return None

    async def halt(self, reason: str) -> None:
        """Stop every module and refuse new moves (a safety incident): the
        Halt event, with where every module came to rest, is journaled."""
        if self.incident is not None:
            return
        self.incident = {"t": self.now, "reason": reason}
        async with self.lock:
            at = dict(self.report.positions) if self.report is not None else {}
            try:
                await self.driver.stop()
                report = await self.driver.sync()
                at, t = dict(report.positions), max(self.now, report.t)
                self.report = report
            except ControllerError as exc:
                reason += f" (and the controller did not answer the stop: {exc})"
                t = self.now
            self.now = t
            self.incident = {"t": t, "reason": reason}
            ev = {"t": t, "action": "Halt", "reason": reason, "at": {m: list(p) for m, p in at.items()}}
            written = self._write([ev], [], ())   # the Halt is the record: a restart reads the incident from it
        await written

    def _apply(self, out: Output, now: float, sessions=()) -> asyncio.Future:
        """Journal what the engine decided; publish once it is committed."""
        bodies = [e.to_json() for e in out.events]
        for ev in bodies:
            self._note(ev)
        records = [(e.id, self.owners.pop(e.id, e.process), self._move_object(e)) for e in out.retired]
        for e in out.retired:
            self.progress.pop(e.id, None)
        return self._write(bodies, records, sessions)

    def _write(self, bodies: list[dict], records: list, sessions) -> asyncio.Future:
        for rid, owner, body in records:
            self.unwritten[rid] = (owner, body)
        fut = self.writer.write(Batch(bodies, records, list(sessions)))

        def written(f: asyncio.Future) -> None:
            for rid, _, _ in records:
                self.unwritten.pop(rid, None)
            if f.cancelled() or f.exception() is not None:
                return
            for seq, ev in zip(f.result(), bodies):
                for sub in list(self.subscribers):
                    sub.offer((seq, {**ev, "seq": seq}))
        if fut.done():
            written(fut)
        else:
            fut.add_done_callback(written)
        return fut

    def _note(self, ev: dict) -> None:
        """What a client sees of its request's own move: path, predicted times, start, finish."""
        action = ev["action"]
        if action == "Commit":
            e = self.engine.requests.get(ev["request"])
            if e is not None and e.module == ev["module"]:
                self.progress[ev["request"]] = {"move": ev["move"], "path": ev["path"],
                                                "predicted_start": ev.get("predicted_start"),
                                                "predicted_finish": ev.get("predicted_finish")}
        elif action in ("Start", "Complete"):
            for p in self.progress.values():
                if p.get("move") == ev["move"]:
                    if action == "Start":
                        p["started"] = ev["t"]
                        p["predicted_finish"] = ev["t"] + path_time(self.world.profile, p["path"])
                    else:
                        p["finished"] = ev["t"]

    # --- state -------------------------------------------------------------------------------

    def state(self) -> dict:
        now = self.clock.now()
        report = self.report
        st = self.engine.state
        modules = []
        for m in self.world.modules:
            u = st.modules[m.id]
            queue = [{"id": r, "session": st.requests[r].process, "waiting_for": st.waiting_reason(st.requests[r])[0]}
                     for r in (u.owner_queue + u.others_queue)]
            at = report.positions[m.id] if report is not None else u.at
            entry = {"id": m.id, "at": list(at), "size": list(m.size), "cable": m.cable.value,
                     "tool": list(m.tool), "state": st.module_state(m.id).value, "owner": u.owner, "queue": queue}
            if u.move is not None:
                mv = st.moves[u.move]
                entry["move"] = {"id": mv.id, "request": mv.request, "path": [list(p) for p in mv.path],
                                 "started": mv.started, "predicted_finish": mv.predicted_finish}
            modules.append(entry)
        return {"t": now, "positions_t": report.t if report is not None else None,
                "workspace": self.world_doc["workspace"], "profile": self.world_doc["profile"],
                "modules": modules, "seq": self.journal.last_seq(), "incident": self.incident,
                "controller": self.driver.describe(),
                "sessions": sum(1 for s in self.sessions.values() if s.left_at is None),
                "stats": {**self.stats.report(), "journal": self.writer.report(),
                          "gc_backlog": gc.get_count()[0]}}

    def busy(self) -> bool:
        """Whether any motion is under way (a pause now could delay what a module waits for)."""
        return any(self._running(mid) is not None for mid in self.engine.state.modules)

    def _running(self, module: str):
        """The module's move under way, if it has one started."""
        st = self.engine.state
        u = st.modules[module]
        mv = st.moves[u.move] if u.move is not None else None
        return mv if mv is not None and mv.started is not None else None

    async def close(self) -> None:
        """Shutting down: the journal flushed and closed, the controller let
        go. Motions under way are not stopped: a controller runs its
        buffered paths to their end, and the restarted daemon takes them up
        where they are."""
        async with self.lock:
            self.writer.close()
            self.journal.close()
            await self.driver.close()


async def _adopt_positions(doc: dict, remote: RemoteDriver) -> dict:
    """A new journal on a running simulator: the world's modules are where
    the simulator has them, once they are at rest (motions left from an
    earlier daemon are waited for; the simulator finishes them)."""
    for _ in range(6000):   # at most ten minutes of motions left over
        report = await remote.sync()
        if not report.running:
            break
        await asyncio.sleep(0.1)
    else:
        raise JournalError("the simulator's modules have not come to rest")
    modules = [{**{k: v for k, v in m.items() if k != "path"}, "at": list(report.positions[m["id"]])}
               for m in doc["modules"]]
    return {**doc, "modules": modules}


def _without_requests(doc: dict) -> dict:
    return {k: v for k, v in doc.items() if k != "requests"}


def _same_world(given: dict, recorded: dict, placed: bool) -> bool:
    """Whether a scenario given again is the journal's world; ``placed``:
    the journal took its modules' places from the controller."""
    def essence(doc: dict) -> dict:
        doc = _without_requests(doc)
        if placed:
            doc["modules"] = [{k: v for k, v in m.items() if k not in ("at", "path")} for m in doc["modules"]]
        return doc
    return essence(given) == essence(recorded)


def _show(p) -> str:
    return f"({p[0]:.3f}, {p[1]:.3f})"


def session_view(s: Session) -> dict:
    return {"id": s.id, "lease_until": s.lease_until}

