"""The simulator as a process of its own (``tether sim``), over a local socket.

Theory of operation. ``tether sim`` runs the kinematic simulator
(tether.runtime.drivers.simulated) on its own clock and serves it on a Unix
socket; the daemon's :class:`RemoteDriver` is its one client. Because the
simulator lives on, the daemon can be stopped, killed or restarted while
modules keep moving; on (re)connecting it asks where every module is and
what it is doing, and reconciles that with its journal.

The protocol is JSON lines: each request ``{"id", "op", ...}`` gets one
answer ``{"id", ...}`` or ``{"id", "error": {"type", "message"}}``.

- ``hello`` -> ``{"origin", "modules": [ids]}``: the simulator's time origin
  (epoch seconds); all other times are seconds since it.
- ``sync`` -> ``{"t", "positions": {id: [x, y]}, "running": {id: {"path",
  "start"}}, "completed": [{"module", "at", "t", "stopped"}]}``: the motions
  that ended since the last sync are handed over once.
- ``execute`` ``{"module", "path", "profile", "start"}``; ``stop``
  ``{"module"?}``; ``fault`` ``{"module", "kind", "rate"?}`` -> ``{}``.
- ``look`` -> ``{"t", "positions"}``: nothing handed over.

One daemon at a time: the connection that said ``hello`` is the daemon's,
and only it may sync, execute and stop; another daemon's hello is refused
while it lasts. Any connection may look and inject a fault (``tether sim
--inject``, the tests). Times on the wire are the simulator's; the driver converts them
by the difference of the two origins (a small number), so nothing is lost
to the size of epoch seconds.
"""

from __future__ import annotations

import asyncio
import json
import os
import time
from collections.abc import Mapping, Sequence
from pathlib import Path

from tether.model.kinematics import KinematicsError, Profile
from tether.runtime.clock import EpochClock
from tether.runtime.drivers.controller import (BadPathError, Completion, ControllerError, ModuleMovingError,
                                               Report, Running, UnknownModuleError)
from tether.runtime.drivers.simulated import SimulatedController

MAX_LINE = 1 << 20
ERRORS = {cls.__name__: cls for cls in (ControllerError, BadPathError, ModuleMovingError, UnknownModuleError)}


class ControllerLost(ControllerError):
    """The controller's process does not answer (it died, or the socket closed)."""


# --- the simulator's side ------------------------------------------------------------------

class SimulatorServer:
    """``tether sim``: the simulator on a Unix socket, one client at a time."""

    def __init__(self, positions: Mapping[str, Sequence[float]], origin: float | None = None) -> None:
        self.origin = time.time() if origin is None else origin
        self.sim = SimulatedController(positions, EpochClock(self.origin))
        self.busy = False
        self.handlers: set[asyncio.Task] = set()

    async def shutdown(self) -> None:
        """Stopping: every connection's handler ends before the server goes."""
        for task in list(self.handlers):
            task.cancel()
        for task in list(self.handlers):
            try:
                await task
            except asyncio.CancelledError:
                pass

    async def handle(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        conn = _Conn()
        task = asyncio.current_task()
        self.handlers.add(task)
        try:
            while line := await reader.readline():
                writer.write(_line(self.answer(line, conn)))
                await writer.drain()
        except (ConnectionError, asyncio.LimitOverrunError, ValueError):
            pass
        except asyncio.CancelledError:   # the simulator stops: this connection ends with it
            pass
        finally:
            self.handlers.discard(task)
            if conn.daemon:
                self.busy = False
            writer.close()

    def answer(self, line: bytes, conn: _Conn) -> dict:
        try:
            msg = json.loads(line)
            if not isinstance(msg, dict):
                raise ValueError("a request is a JSON object")
        except ValueError as exc:
            return {"id": None, "error": {"type": "ControllerError", "message": f"malformed request: {exc}"}}
        try:
            return {"id": msg.get("id"), **self._do(msg, conn)}
        except ControllerError as exc:
            return {"id": msg.get("id"), "error": {"type": type(exc).__name__, "message": str(exc)}}
        except (KeyError, TypeError, ValueError, KinematicsError) as exc:
            return {"id": msg.get("id"), "error": {"type": "ControllerError", "message": f"bad request: {exc!r}"}}

    def _do(self, msg: dict, conn: _Conn) -> dict:
        op, sim = msg.get("op"), self.sim
        if op == "hello":
            if self.busy and not conn.daemon:
                raise ControllerError("the simulator is in use by another daemon")
            self.busy = conn.daemon = True
            return {"origin": self.origin, "modules": list(sim.module_ids())}
        if op == "look":   # anyone may look: where the modules are, nothing handed over
            return {"t": sim.now(), "positions": {m: list(p) for m, p in sim.positions().items()}}
        if op == "fault":  # anyone may inject a fault (a test, an operator's drill)
            sim.inject(msg["module"], msg["kind"], msg.get("rate", (0.0, 0.0)))
            return {}
        if not conn.daemon:
            raise ControllerError(f"{op!r} is for the daemon's connection only (send hello first)")
        if op == "sync":
            now, done, positions, running = sim.snapshot()
            return {"t": now,
                    "positions": {m: list(p) for m, p in positions.items()},
                    "running": {m: {"path": [list(p) for p in mo.points], "start": mo.start}
                                for m, mo in running.items()},
                    "completed": [{"module": c.module_id, "at": list(c.at), "t": c.t, "stopped": c.stopped}
                                  for c in done]}
        if op == "execute":
            sim.execute(msg["module"], msg["path"], Profile.from_pairs(msg["profile"]), start=msg["start"])
            return {}
        if op == "stop":
            sim.stop(msg.get("module"))
            return {}
        raise ControllerError(f"unknown op {op!r}")


class _Conn:
    """One connection to the simulator: the daemon's (after hello) or a bystander's."""

    def __init__(self) -> None:
        self.daemon = False


def _line(obj: dict) -> bytes:
    return (json.dumps(obj) + "\n").encode()


async def serve_simulator(path: Path, positions: Mapping[str, Sequence[float]], stop: asyncio.Event,
                          ready=None) -> None:
    """Serve the simulator on the Unix socket ``path`` until ``stop`` is set."""
    server_side = SimulatorServer(positions)
    if path.exists() or path.is_symlink():
        path.unlink()
    server = await asyncio.start_unix_server(server_side.handle, path=str(path), limit=MAX_LINE)
    os.chmod(path, 0o600)
    if ready is not None:
        ready(path)
    try:
        async with server:
            await stop.wait()
            server.close()
            await server_side.shutdown()
    finally:
        if path.exists():
            path.unlink()


# --- the daemon's side ---------------------------------------------------------------------

class RemoteDriver:
    """The :class:`~tether.runtime.drivers.controller.Driver` of a ``tether sim`` process."""

    def __init__(self, path: Path, reader: asyncio.StreamReader, writer: asyncio.StreamWriter,
                 offset: float, modules: tuple[str, ...]) -> None:
        self.path, self.reader, self.writer = path, reader, writer
        self.offset = offset        # simulator time = daemon time + offset
        self.modules = modules
        self.calls = 0
        self.lock = asyncio.Lock()

    @classmethod
    async def connect(cls, path: Path | str, origin: float) -> RemoteDriver:
        """Connect to ``tether sim`` at ``path``; ``origin`` is the daemon's time origin."""
        path = Path(path)
        try:
            reader, writer = await asyncio.open_unix_connection(str(path), limit=MAX_LINE)
        except OSError as exc:
            raise ControllerLost(f"no simulator answers at {path} ({exc.strerror or exc}); start one with "
                                 f"`tether sim --socket {path}`") from None
        driver = cls(path, reader, writer, 0.0, ())
        hello = await driver._call("hello")
        driver.offset = origin - float(hello["origin"])
        driver.modules = tuple(hello["modules"])
        return driver

    async def _call(self, op: str, **fields) -> dict:
        async with self.lock:
            self.calls += 1
            try:
                self.writer.write(_line({"id": self.calls, "op": op, **fields}))
                await self.writer.drain()
                line = await self.reader.readline()
            except (OSError, asyncio.LimitOverrunError, ValueError) as exc:
                raise ControllerLost(f"the simulator at {self.path} stopped answering ({exc})") from None
        if not line:
            raise ControllerLost(f"the simulator at {self.path} closed the connection")
        reply = json.loads(line)
        err = reply.get("error")
        if err is not None:
            raise ERRORS.get(err.get("type"), ControllerError)(err.get("message", "refused"))
        if reply.get("id") != self.calls:
            raise ControllerLost(f"the simulator at {self.path} answered out of turn")
        return reply

    async def sync(self) -> Report:
        r = await self._call("sync")
        off = self.offset
        return Report(r["t"] - off,
                      {m: (p[0], p[1]) for m, p in r["positions"].items()},
                      {m: Running(tuple((p[0], p[1]) for p in mo["path"]), mo["start"] - off)
                       for m, mo in r["running"].items()},
                      tuple(Completion(c["module"], (c["at"][0], c["at"][1]), c["t"] - off, c["stopped"])
                            for c in r["completed"]))

    async def execute(self, module_id: str, path_points: Sequence[Sequence[float]], profile: Profile,
                      start: float) -> None:
        await self._call("execute", module=module_id, path=[list(p) for p in path_points],
                         profile=[list(p) for p in profile.pairs], start=start + self.offset)

    async def stop(self, module_id: str | None = None) -> None:
        await self._call("stop", **({} if module_id is None else {"module": module_id}))

    async def inject(self, module_id: str, kind: str, rate: Sequence[float] = (0.0, 0.0)) -> None:
        await self._call("fault", module=module_id, kind=kind, rate=list(rate))

    async def close(self) -> None:
        self.writer.close()
        try:
            await self.writer.wait_closed()
        except OSError:
            pass

    def describe(self) -> str:
        return f"the simulator at {self.path}"


def ask(path: Path | str, op: str, /, **fields) -> dict:
    """One blocking request to a running ``tether sim`` (``look``, ``fault``),
    for the CLI and the tests; ControllerError when it refuses or is absent."""
    import socket
    try:
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as sock:
            sock.settimeout(5.0)
            sock.connect(str(path))
            sock.sendall(_line({"id": 1, "op": op, **fields}))
            data = b""
            while not data.endswith(b"\n"):
                chunk = sock.recv(65536)
                if not chunk:
                    break
                data += chunk
    except OSError as exc:
        raise ControllerLost(f"no simulator answers at {path} ({exc.strerror or exc})") from None
    reply = json.loads(data) if data else {"error": {"type": "ControllerLost", "message": "no answer"}}
    if "error" in reply:
        raise ERRORS.get(reply["error"].get("type"), ControllerError)(reply["error"].get("message", "refused"))
    return reply
