"""The daemon's HTTP and WebSocket API (docs/design.md §9), on aiohttp.

Handlers are thin: they read and check the input against one schema
(msgspec structs that refuse unknown fields), call the daemon, and write
JSON. Every refusal is a 4xx with ``{"error": {"code", "message",
"field"?}}`` and changes nothing; an oversized body is refused (413) before
it is read; a bug answers 500 with the same shape, never a dropped
connection.

Routes (a session's token goes in ``Authorization: Bearer ...``; the
WebSocket also takes ``?token=``, since browsers cannot set its headers):

- ``POST /v1/sessions`` ``{"lease"?}`` -> ``{"id", "token", "lease"}``
- ``DELETE /v1/sessions/{id}``: the session leaves
- ``POST /v1/moves`` ``{"module", "to", "attributes"?}`` -> the move
- ``GET /v1/moves?status=``, ``GET /v1/moves/{id}``, ``DELETE /v1/moves/{id}``
- ``GET /v1/state`` (no token): modules, positions, queues, incident, statistics
- ``GET /v1/events?since=N``: a WebSocket of trace events, each with ``seq``;
  ``since`` replays what followed event N from the journal. Each client has
  its own bounded queue and sender; one that stops reading is closed (1008)
  and never slows the control loop.
- ``GET /v1/``: a JSON index of the API.
- ``GET /``: the live display (static/index.html), and ``GET /static/{name}``
  its script and style sheet: plain files of this package, nothing built,
  nothing fetched from elsewhere. The display is a client like any other: it
  opens a session of its own and uses only the routes above.
"""

from __future__ import annotations

import asyncio
import json
import math
import re
import traceback
from importlib.resources import files

import msgspec
from aiohttp import WSCloseCode, WSMsgType, web

from tether.runtime.daemon.core import ApiError, Daemon, Subscriber

MAX_BODY = 64 * 1024
MAX_LEASE = 24 * 3600.0


class SessionBody(msgspec.Struct, forbid_unknown_fields=True):
    lease: float | None = None


class MoveBody(msgspec.Struct, forbid_unknown_fields=True):
    module: str
    to: tuple[float, float]
    attributes: list[str] = []


STATIC = files("tether.runtime.daemon") / "static"
STATIC_TYPES = {".html": "text/html", ".js": "text/javascript", ".css": "text/css",
                ".svg": "image/svg+xml", ".png": "image/png"}
STATIC_NAME = re.compile(r"[A-Za-z0-9_-][A-Za-z0-9_.-]*")

DAEMON = web.AppKey("daemon", Daemon)
SOCKETS = web.AppKey("sockets", set)


def _decode(raw: bytes, kind: type):
    try:
        return msgspec.json.decode(raw or b"{}", type=kind)
    except msgspec.ValidationError as exc:
        text = str(exc)
        found = re.search(r" - at `\$\.?([^`]*)`", text)
        field = found.group(1) if found else None
        unknown = re.match(r"Object contains unknown field `([^`]*)`", text)
        if unknown:
            field = (field + "." if field else "") + unknown.group(1)
        raise ApiError(400, "invalid", text.split(" - at ")[0], field) from None
    except msgspec.DecodeError as exc:
        raise ApiError(400, "not_json", f"the body is not valid JSON: {exc}") from None


def _token(request: web.Request) -> str | None:
    auth = request.headers.get("Authorization", "")
    if auth.startswith("Bearer "):
        return auth[7:].strip()
    return request.query.get("token")


def _json(body: object, status: int = 200) -> web.Response:
    return web.Response(text=json.dumps(body), status=status, content_type="application/json")


@web.middleware
async def errors(request: web.Request, handler):
    try:
        return await handler(request)
    except ApiError as exc:
        return _json(exc.body(), exc.status)
    except web.HTTPException as exc:
        if exc.status < 400:
            raise
        code = {404: "not_found", 405: "method_not_allowed", 413: "too_large"}.get(exc.status, "http_error")
        return _json({"error": {"code": code, "message": exc.reason}}, exc.status)
    except Exception as exc:   # a bug: say so in the same shape, keep serving
        traceback.print_exc()
        return _json({"error": {"code": "internal", "message": f"{type(exc).__name__}: {exc}"}}, 500)


async def create_session(request: web.Request) -> web.Response:
    daemon = request.app[DAEMON]
    body = _decode(await request.read(), SessionBody)
    if body.lease is not None and not (math.isfinite(body.lease) and 1.0 <= body.lease <= MAX_LEASE):
        raise ApiError(400, "invalid", f"lease must be between 1 and {MAX_LEASE:g} s", "lease")
    s, token = await daemon.new_session(body.lease)
    return _json({"id": s.id, "token": token, "lease": s.lease}, 201)


async def delete_session(request: web.Request) -> web.Response:
    daemon = request.app[DAEMON]
    s = daemon.authenticate(_token(request))
    if s.id != request.match_info["sid"]:
        raise ApiError(403, "forbidden", "a session may end only itself")
    await daemon.end_session(s)
    return _json({"id": s.id, "left": True})


async def submit_move(request: web.Request) -> web.Response:
    daemon = request.app[DAEMON]
    began = daemon.perf()
    try:
        return await _submit_move(request, daemon)
    finally:   # from the handler's start (headers parsed) to the answer made: the daemon's own part
        daemon.stats.acks.append(daemon.perf() - began)


async def _submit_move(request: web.Request, daemon: Daemon) -> web.Response:
    s = daemon.authenticate(_token(request))
    body = _decode(await request.read(), MoveBody)
    for i, v in enumerate(body.to):
        if not math.isfinite(v):
            raise ApiError(400, "invalid", "coordinates must be finite numbers", f"to[{i}]")
    if not body.module:
        raise ApiError(400, "invalid", "module must be a non-empty string", "module")
    return _json(await daemon.submit(s, body.module, (float(body.to[0]), float(body.to[1])), tuple(body.attributes)), 201)


async def get_move(request: web.Request) -> web.Response:
    daemon = request.app[DAEMON]
    return _json(daemon.move(daemon.authenticate(_token(request)), request.match_info["rid"]))


async def list_moves(request: web.Request) -> web.Response:
    daemon = request.app[DAEMON]
    s = daemon.authenticate(_token(request))
    status = request.query.get("status")
    known = ("queued", "committed", "moving", "done", "rejected", "cancelled")
    if status is not None and status not in known:
        raise ApiError(400, "invalid", f"status must be one of {', '.join(known)}", "status")
    return _json({"moves": daemon.moves(s, status)})


async def cancel_move(request: web.Request) -> web.Response:
    daemon = request.app[DAEMON]
    return _json(await daemon.cancel(daemon.authenticate(_token(request)), request.match_info["rid"]))


async def get_state(request: web.Request) -> web.Response:
    return _json(request.app[DAEMON].state())


async def index(request: web.Request) -> web.Response:
    daemon = request.app[DAEMON]
    return _json({"service": "tether", "api": "/v1/", "display": "/", "state": "/v1/state", "events": "/v1/events",
                  "modules": [m.id for m in daemon.world.modules]})


def _static_file(name: str) -> web.Response:
    """A file of the display, read afresh each time (they are small), never cached stale."""
    suffix = name[name.rfind("."):] if "." in name else ""
    kind = STATIC_TYPES.get(suffix)
    if kind is None or not STATIC_NAME.fullmatch(name) or ".." in name:
        raise ApiError(404, "not_found", f"no static file {name!r}")
    try:
        body = (STATIC / name).read_bytes()
    except (FileNotFoundError, IsADirectoryError, NotADirectoryError):
        raise ApiError(404, "not_found", f"no static file {name!r}") from None
    charset = "utf-8" if kind.startswith("text/") or kind.endswith("+xml") else None
    return web.Response(body=body, content_type=kind, charset=charset, headers={"Cache-Control": "no-cache"})


async def display(request: web.Request) -> web.Response:
    return _static_file("index.html")


async def static(request: web.Request) -> web.Response:
    return _static_file(request.match_info["name"])


async def events(request: web.Request) -> web.StreamResponse:
    daemon = request.app[DAEMON]
    s = daemon.authenticate(_token(request))
    since_text = request.query.get("since")
    try:
        since = int(since_text) if since_text is not None else None
    except ValueError:
        raise ApiError(400, "invalid", "since must be an integer (a sequence number)", "since") from None
    ws = web.WebSocketResponse(autoping=False, max_msg_size=MAX_BODY)
    await ws.prepare(request)
    sub = Subscriber()
    daemon.subscribers.add(sub)            # first subscribe, then read the backlog: nothing falls between
    backlog = daemon.journal.events(since) if since is not None else []
    upto = backlog[-1][0] if backlog else (since or 0)
    request.app[SOCKETS].add(ws)
    try:
        async with asyncio.TaskGroup() as tg:
            tg.create_task(_send(ws, sub, backlog, upto))
            tg.create_task(_receive(ws, daemon, s))
    finally:
        daemon.subscribers.discard(sub)
        request.app[SOCKETS].discard(ws)
    return ws


async def _send(ws: web.WebSocketResponse, sub: Subscriber, backlog: list, upto: int) -> None:
    for seq, ev in backlog:
        await ws.send_str(json.dumps({**ev, "seq": seq}))
    while not ws.closed:
        try:
            item = await asyncio.wait_for(sub.queue.get(), timeout=0.5)
        except TimeoutError:
            continue   # look again whether the socket closed
        if item is None:   # overflowed: the client stopped reading
            await ws.close(code=WSCloseCode.POLICY_VIOLATION, message=b"too slow: events were not read")
            return
        seq, ev = item
        if seq > upto and not ws.closed:
            await ws.send_str(json.dumps(ev))


async def _receive(ws: web.WebSocketResponse, daemon: Daemon, s) -> None:
    async for msg in ws:
        if msg.type == WSMsgType.PING:
            await ws.pong(msg.data)
        if msg.type in (WSMsgType.PING, WSMsgType.TEXT):
            s.lease_until = daemon.clock.now() + s.lease     # a ping renews the lease
    if not ws.closed:
        await ws.close()


def make_app(daemon: Daemon) -> web.Application:
    app = web.Application(middlewares=[errors], client_max_size=MAX_BODY)
    app[DAEMON] = daemon
    app[SOCKETS] = set()
    app.router.add_get("/", display)
    app.router.add_get("/static/{name}", static)
    app.router.add_get("/v1/", index)
    app.router.add_post("/v1/sessions", create_session)
    app.router.add_delete("/v1/sessions/{sid}", delete_session)
    app.router.add_post("/v1/moves", submit_move)
    app.router.add_get("/v1/moves", list_moves)
    app.router.add_get("/v1/moves/{rid}", get_move)
    app.router.add_delete("/v1/moves/{rid}", cancel_move)
    app.router.add_get("/v1/state", get_state)
    app.router.add_get("/v1/events", events)
    return app


async def close_sockets(app: web.Application) -> None:
    """Shutting down: every WebSocket closed with 1001 (going away)."""
    for ws in list(app[SOCKETS]):
        await ws.close(code=WSCloseCode.GOING_AWAY, message=b"the daemon is shutting down")
