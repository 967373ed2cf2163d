"""The daemon's core: sessions, the engine, the controller, the journal, the monitor.

Theory of operation. The daemon is the one process that talks to the
controller. It is a thin shell around the model's engine
(tether.model.engine): every rule is the engine's; the daemon feeds it what
happened and carries out what it decides.

- **Sessions** are the paper's processes: the engine's ``process`` is the
  session's id. A session holds a bearer token (only its SHA-256 hash is
  kept) and a lease, renewed by every call; an expired lease, like
  ``DELETE /v1/sessions/{id}``, is the spec's LeaveProcess.
- **A control cycle** (:meth:`Daemon.cycle`) polls the controller for
  completions and feeds them to the engine, runs the engine's cycle, sends
  the controller the paths to execute, records everything in the journal,
  publishes the events to the WebSocket subscribers, and checks the
  shadows at the controller's positions with the independent monitor. A
  cycle runs on the periodic tick, at once on a request's arrival (so its
  answer already says whether it was rejected, committed or started), and
  when the engine says it needs one.
- **The journal** holds the trace and the records; a request is
  acknowledged only once they are committed. After a restart the trace is
  replayed through the model's replay, which hands back the engine in the
  state the trace left it, and the controller is told to go on with the
  motions that were under way.

Everything here runs on the event loop's thread, so the engine is never
used concurrently; nothing here awaits.
"""

from __future__ import annotations

import asyncio
import hashlib
import hmac
import json
import secrets
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from tether.model.engine import Engine, EngineError, Output
from tether.model.errors import TetherError
from tether.model.kinematics import path_time
from tether.model.replay import resume
from tether.model.scenario import load_scenario
from tether.model.scheduler import RequestRecord, Status
from tether.model.world import Request, Scenario
from tether.runtime.clock import Clock, EpochClock
from tether.runtime.daemon.journal import Journal, JournalError, SessionRow
from tether.runtime.drivers.simulated import SimulatedController
from tether.runtime.monitor import Body, collisions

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
        self.decisions: deque[float] = deque(maxlen=keep)
        self.cycles = 0

    @staticmethod
    def _summary(xs) -> dict:
        if not xs:
            return {"count": 0}
        s = sorted(xs)
        pick = lambda q: s[min(len(s) - 1, int(q * (len(s) - 1)))]
        return {"count": len(s), "p50_ms": pick(0.5) * 1e3, "p99_ms": pick(0.99) * 1e3, "max_ms": s[-1] * 1e3}

    def report(self) -> dict:
        return {"cycles": self.cycles, "tick_lateness": self._summary(self.lateness),
                "decision_time": self._summary(self.decisions)}


class Daemon:
    """The workcell's controller: see the module docstring."""

    def __init__(self, world: Scenario, world_doc: dict, journal: Journal, clock: Clock,
                 controller: SimulatedController, engine: Engine, lease: float = DEFAULT_LEASE,
                 perf: Callable[[], float] = time.perf_counter) -> None:
        self.world, self.world_doc = world, world_doc
        self.journal, self.clock, self.controller, self.engine = journal, clock, controller, engine
        self.lease = lease
        self.perf = perf
        self.sessions: dict[str, Session] = {}
        self.progress: dict[str, dict] = {}         # rid -> what the trace says of its own move
        self.owners: dict[str, str] = {}            # rid -> session id, for open requests
        self.subscribers: set[Subscriber] = set()
        self.stats = Stats()
        self.incident: dict | None = None
        self.wanted: float | None = None            # when the engine wants its next cycle
        self.bodies = {m["id"]: Body(tuple(m["size"]), m["cable"], tuple(m.get("tool", [0.0, 0.0])))
                       for m in world_doc["modules"]}
        ws = world_doc["workspace"]
        self.platen = (float(ws["width"]), float(ws["height"]), float(ws.get("clearance", 0.0)))

    # --- opening: a new journal, or recovery from one --------------------------------

    @classmethod
    def open(cls, data: Path | str, world_doc: dict | None, lease: float = DEFAULT_LEASE,
             durable: bool = False) -> Daemon:
        """The daemon for the journal in ``data``: a new one for ``world_doc``
        (the world only: a scenario's requests are not submitted), or the
        one the journal records, recovered. A journal of another world is refused."""
        journal = Journal(data, durable=durable)
        recorded = journal.meta("world")
        if recorded is None:
            if world_doc is None:
                raise JournalError(f"{journal.path} is empty and no world was given")
            doc = {k: v for k, v in world_doc.items() if k != "requests"}
            world = load_scenario(json.loads(json.dumps(doc)))
            journal.set_meta(world=json.dumps(doc), origin=repr(time.time()))
        else:
            doc = json.loads(recorded)
            if world_doc is not None and {k: v for k, v in world_doc.items() if k != "requests"} != doc:
                raise JournalError(f"{journal.path} records another world; start with an empty --data "
                                   "directory, or without --scenario to resume it")
            world = load_scenario(doc)
        clock = EpochClock(float(journal.meta("origin")))
        events = journal.events()
        verdict, engine = resume(world, [(seq, ev) for seq, ev in events])   # the rules of tether validate
        if not verdict.valid:
            raise JournalError(f"the journal's trace does not replay: {verdict}")
        controller = SimulatedController({mid: u.at for mid, u in engine.state.modules.items()}, clock)
        daemon = cls(world, doc, journal, clock, controller, engine, lease)
        daemon._recover(events)
        incident = journal.meta("incident")
        if incident is not None:
            daemon.incident = json.loads(incident)
        return daemon

    def _recover(self, events: list[tuple[int, dict]]) -> None:
        """Sessions, owners of open requests and their progress, and the
        motions under way (the simulated modules went on by the kinematics)."""
        for row in self.journal.sessions():
            self.sessions[row.id] = Session(row.id, row.token_hash, row.created, row.lease_until, row.left_at, row.lease)
        for rid, e in self.engine.requests.items():
            self.owners[rid] = e.process
        for _, ev in events:
            self._note(ev)
        for mv in self.engine.state.moves.values():
            if mv.started is not None:
                self.controller.execute(mv.module, list(mv.path), self.world.profile, start=mv.started)
        now = self.clock.now()
        for s in self.sessions.values():   # a restart is no one's fault: leases start afresh
            if s.left_at is None:
                s.lease_until = max(s.lease_until, now + s.lease)
        self.journal.record(sessions=[s.row() for s in self.sessions.values()])

    # --- sessions --------------------------------------------------------------------

    def new_session(self, lease: float | None = None) -> tuple[Session, str]:
        token = secrets.token_hex(16)   # 128 bits
        now = self.clock.now()
        lease = self.lease if lease is None else lease
        s = Session("s" + secrets.token_hex(6), _hash(token), now, now + lease, lease=lease)
        self.sessions[s.id] = s
        self.journal.record(sessions=[s.row()])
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

    def end_session(self, s: Session) -> None:
        """The session leaves: the spec's LeaveProcess."""
        if s.left_at is not None:
            return
        self._settle()
        now = self.clock.now()
        s.left_at = now
        self._apply(self.engine.leave(s.id, now), now, sessions=[s.row()])
        self.cycle(now)

    def expire_leases(self) -> list[str]:
        now = self.clock.now()
        gone = [s for s in self.sessions.values() if s.left_at is None and s.lease_until < now]
        for s in gone:
            self.end_session(s)
        return [s.id for s in gone]

    # --- moves ---------------------------------------------------------------------------

    def submit(self, s: Session, module: str, to: tuple[float, float], attributes: tuple[str, ...]) -> dict:
        if self.incident is not None:
            raise ApiError(409, "halted", f"the cell is halted: {self.incident['reason']}")
        self._settle()
        now = self.clock.now()
        out = self.engine.submit(Request(s.id, module, to, attributes), now)
        rid = out.events[0].request
        self.owners[rid] = s.id
        self._apply(out, now)
        self.cycle(now)   # a request's arrival runs a cycle: the answer says what became of it
        return self.move(s, rid)

    def move(self, s: Session, rid: str) -> dict:
        e = self.engine.requests.get(rid)
        if e is not None:
            if e.process != s.id:
                raise ApiError(403, "forbidden", f"move {rid} belongs to another session")
            return self._move_object(e)
        found = self.journal.request(rid)
        if found is None:
            raise ApiError(404, "not_found", f"no move {rid}")
        owner, body = found
        if owner != s.id:
            raise ApiError(403, "forbidden", f"move {rid} belongs to another session")
        return body

    def moves(self, s: Session, status: str | None = None) -> list[dict]:
        done = {b["id"]: b for b in self.journal.requests_of(s.id)}
        live = {rid: self._move_object(e) for rid, e in self.engine.requests.items() if e.process == s.id}
        out = list({**done, **live}.values())
        return [m for m in out if status is None or m["status"] == status]

    def cancel(self, s: Session, rid: str) -> dict:
        e = self.engine.requests.get(rid)
        if e is None:
            self.move(s, rid)   # 404 or 403, else it is finished:
            raise ApiError(409, "finished", f"move {rid} is {self.move(s, rid)['status']} already")
        if e.process != s.id:
            raise ApiError(403, "forbidden", f"move {rid} belongs to another session")
        self._settle()
        now = self.clock.now()
        try:
            out = self.engine.cancel(rid, s.id, now)
        except EngineError as refused:
            raise ApiError(409, "committed" if e.status in (Status.COMMITTED, Status.MOVING) else "conflict",
                           str(refused)) from None
        self._apply(out, now)
        self.cycle(now)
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

    # --- the control cycle ---------------------------------------------------------------

    def cycle(self, now: float | None = None) -> None:
        """One control cycle (see the module docstring). ``now``: the time
        of what just arrived (a request, a cancel, a departure), settled
        already, so that its verdict comes at the same instant."""
        if self.incident is not None:
            return
        began = self.perf()
        if now is None:
            self._settle()
            now = self.clock.now()
        out = self.engine.cycle(now)
        for cmd in out.commands:   # time-stamped: the motion runs exactly as the trace's Start says
            self.controller.execute(cmd.module, list(cmd.path), self.world.profile, start=now)
        self._apply(out, now)
        self.wanted = self.engine.wake(now)
        self.stats.decisions.append(self.perf() - began)
        self.stats.cycles += 1
        self._watch(now)

    def _settle(self) -> None:
        """Motions that ended, to the engine, each at its kinematic time:
        before anything else happens now, so the trace's times never go back."""
        for done in self.controller.poll_completed():
            if not done.stopped:
                self._apply(self.engine.completed(done.module_id, done.at, done.t), done.t)

    def _watch(self, now: float) -> None:
        """The independent monitor, at the controller's positions."""
        width, height, clearance = self.platen
        hits = collisions(self.bodies, self.controller.positions(), width, height, clearance)
        if hits:
            a, b = hits[0]
            self.halt(f"the shadows of {a} and {b} overlap at t={now:.3f}")

    def halt(self, reason: str) -> None:
        """Stop every module and refuse new moves (a safety incident)."""
        if self.incident is not None:
            return
        self.controller.stop()
        self.incident = {"t": self.clock.now(), "reason": reason}
        self.journal.set_meta(incident=json.dumps(self.incident))

    def _apply(self, out: Output, now: float, sessions=()) -> None:
        """Journal what the engine decided (committed before anyone is told), then publish."""
        bodies = [e.to_json() for e in out.events]
        for ev in bodies:
            self._note(ev)
        records = [(e.id, self.owners.pop(e.id, e.process), self._move_object(e)) for e in out.retired]
        for e in out.retired:
            self.progress.pop(e.id, None)
        seqs = self.journal.record(bodies, records, sessions)
        for seq, ev in zip(seqs, bodies):
            for sub in list(self.subscribers):
                sub.offer((seq, {**ev, "seq": seq}))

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
        positions = self.controller.positions()
        st = self.engine.state
        modules = []
        for m in self.world.modules:
            u = st.modules[m.id]
            queue = [{"id": r, "session": st.requests[r].process, "waiting_for": st.waiting_reason(st.requests[r])[0]}
                     for r in (u.owner_queue + u.others_queue)]
            entry = {"id": m.id, "at": list(positions[m.id]), "size": list(m.size), "cable": m.cable.value,
                     "tool": list(m.tool), "state": st.module_state(m.id).value, "owner": u.owner, "queue": queue}
            if u.move is not None:
                mv = st.moves[u.move]
                entry["move"] = {"id": mv.id, "request": mv.request, "path": [list(p) for p in mv.path],
                                 "started": mv.started, "predicted_finish": mv.predicted_finish}
            modules.append(entry)
        return {"t": now, "workspace": self.world_doc["workspace"], "profile": self.world_doc["profile"],
                "modules": modules, "seq": self.journal.last_seq(), "incident": self.incident,
                "sessions": sum(1 for s in self.sessions.values() if s.left_at is None),
                "stats": self.stats.report()}

    def close(self) -> None:
        """Shutting down: the journal closed. Motions under way are not
        stopped: a controller runs its buffered paths to their end, and the
        restarted daemon takes them up where the kinematics put them."""
        self.journal.close()

    def trace(self) -> list[dict]:
        return [ev for _, ev in self.journal.events()]


def session_view(s: Session) -> dict:
    return {"id": s.id, "lease_until": s.lease_until}

