"""tether.client: talk to a running tether daemon (docs/design.md §9).

A :class:`Client` (blocking, httpx) or an :class:`AsyncClient` (asyncio,
httpx and websockets) is one session: the paper's process. Creating it
opens the session; closing it (or leaving its ``with`` block) ends it, and
the daemon then releases what the session owned and cancels its requests
not yet committed. Results are typed (:class:`Move`, :class:`State`); the
API's refusals are :class:`ApiError` (with the HTTP status, the code, the
message and the field); a daemon that does not answer is
:class:`NoDaemon`. The client imports nothing of the model.
"""

from __future__ import annotations

import json
import time
from collections.abc import AsyncIterator, Iterable
from dataclasses import dataclass, field

import httpx

DEFAULT_URL = "http://127.0.0.1:8765"
FINAL = ("done", "rejected", "cancelled")


class ClientError(Exception):
    """Root of the client's errors."""


class NoDaemon(ClientError):
    """No daemon answers at the URL."""


class ApiError(ClientError):
    """The daemon refused a call."""

    def __init__(self, status: int, code: str, message: str, field: str | None = None) -> None:
        super().__init__(f"{message} ({status} {code}{', field ' + field if field else ''})")
        self.status, self.code, self.message, self.field = status, code, message, field


@dataclass(frozen=True)
class Move:
    id: str
    module: str
    to: tuple[float, float]
    status: str
    attributes: tuple[str, ...] = ()
    path: tuple[tuple[float, float], ...] | None = None
    reason: str | None = None
    waiting_for: str | None = None
    predicted_start: float | None = None
    predicted_finish: float | None = None
    started: float | None = None
    finished: float | None = None

    @property
    def final(self) -> bool:
        return self.status in FINAL

    @staticmethod
    def of(doc: dict) -> Move:
        path = tuple(tuple(p) for p in doc["path"]) if doc.get("path") else None
        return Move(doc["id"], doc["module"], tuple(doc["to"]), doc["status"], tuple(doc.get("attributes", ())),
                    path, doc.get("reason"), doc.get("waiting_for"), doc.get("predicted_start"),
                    doc.get("predicted_finish"), doc.get("started"), doc.get("finished"))


@dataclass(frozen=True)
class ModuleInfo:
    id: str
    at: tuple[float, float]
    state: str
    owner: str | None
    cable: str
    size: tuple[float, float]
    queue: tuple[dict, ...] = ()


@dataclass(frozen=True)
class State:
    t: float
    modules: tuple[ModuleInfo, ...]
    incident: dict | None
    stats: dict = field(default_factory=dict)
    raw: dict = field(default_factory=dict, repr=False)

    @staticmethod
    def of(doc: dict) -> State:
        mods = tuple(ModuleInfo(m["id"], tuple(m["at"]), m["state"], m["owner"], m["cable"], tuple(m["size"]),
                                tuple(m.get("queue", ()))) for m in doc["modules"])
        return State(doc["t"], mods, doc.get("incident"), doc.get("stats", {}), doc)


def _check(response: httpx.Response) -> dict:
    try:
        body = response.json()
    except json.JSONDecodeError:
        raise ApiError(response.status_code, "not_json", response.text[:200]) from None
    if response.status_code >= 400:
        err = body.get("error", {}) if isinstance(body, dict) else {}
        raise ApiError(response.status_code, err.get("code", "error"), err.get("message", str(body)), err.get("field"))
    return body


def _body(module: str, to: Iterable[float], attributes: Iterable[str]) -> dict:
    return {"module": module, "to": list(to), "attributes": list(attributes)}


class Client:
    """One session with the daemon at ``url`` (blocking)."""

    def __init__(self, url: str = DEFAULT_URL, lease: float | None = None, timeout: float = 10.0,
                 session: tuple[str, str] | None = None) -> None:
        self.url = url.rstrip("/")
        self.http = httpx.Client(base_url=self.url, timeout=timeout)
        if session is not None:
            self.id, self.token = session
        else:
            doc = self._call("POST", "/v1/sessions", json={} if lease is None else {"lease": lease}, auth=False)
            self.id, self.token = doc["id"], doc["token"]

    def _call(self, method: str, path: str, auth: bool = True, **kw) -> dict:
        headers = {"Authorization": f"Bearer {self.token}"} if auth else {}
        try:
            return _check(self.http.request(method, path, headers=headers, **kw))
        except httpx.TransportError as exc:
            raise NoDaemon(f"no tether daemon answers at {self.url} ({exc})") from None

    def move(self, module: str, to: Iterable[float], attributes: Iterable[str] = ()) -> Move:
        return Move.of(self._call("POST", "/v1/moves", json=_body(module, to, attributes)))

    def get(self, move_id: str) -> Move:
        return Move.of(self._call("GET", f"/v1/moves/{move_id}"))

    def moves(self, status: str | None = None) -> list[Move]:
        params = {"status": status} if status else None
        return [Move.of(m) for m in self._call("GET", "/v1/moves", params=params)["moves"]]

    def cancel(self, move_id: str) -> Move:
        return Move.of(self._call("DELETE", f"/v1/moves/{move_id}"))

    def wait(self, move_id: str, timeout: float = 60.0, poll: float = 0.05, progress=None) -> Move:
        """Poll until the move is done, rejected or cancelled (notify by polling)."""
        end = time.monotonic() + timeout
        while True:
            m = self.get(move_id)
            if progress is not None:
                progress(m)
            if m.final:
                return m
            if time.monotonic() > end:
                raise ClientError(f"move {move_id} is still {m.status} after {timeout:g} s")
            time.sleep(poll)

    def state(self) -> State:
        return State.of(self._call("GET", "/v1/state", auth=False))

    def close(self) -> None:
        """End the session (the daemon releases what it owned)."""
        try:
            self._call("DELETE", f"/v1/sessions/{self.id}")
        finally:
            self.http.close()

    def __enter__(self) -> Client:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def state(url: str = DEFAULT_URL, timeout: float = 5.0) -> State:
    """The daemon's state, without a session."""
    try:
        return State.of(_check(httpx.get(url.rstrip("/") + "/v1/state", timeout=timeout)))
    except httpx.TransportError as exc:
        raise NoDaemon(f"no tether daemon answers at {url} ({exc})") from None


class AsyncClient:
    """One session with the daemon at ``url`` (asyncio); ``await AsyncClient.open(url)``."""

    def __init__(self, url: str, http: httpx.AsyncClient, sid: str, token: str) -> None:
        self.url, self.http, self.id, self.token = url, http, sid, token

    @classmethod
    async def open(cls, url: str = DEFAULT_URL, lease: float | None = None, timeout: float = 10.0) -> AsyncClient:
        http = httpx.AsyncClient(base_url=url.rstrip("/"), timeout=timeout)
        try:
            doc = _check(await http.post("/v1/sessions", json={} if lease is None else {"lease": lease}))
        except httpx.TransportError as exc:
            await http.aclose()
            raise NoDaemon(f"no tether daemon answers at {url} ({exc})") from None
        return cls(url.rstrip("/"), http, doc["id"], doc["token"])

    async def _call(self, method: str, path: str, **kw) -> dict:
        try:
            return _check(await self.http.request(method, path, headers={"Authorization": f"Bearer {self.token}"},
                                                  **kw))
        except httpx.TransportError as exc:
            raise NoDaemon(f"no tether daemon answers at {self.url} ({exc})") from None

    async def move(self, module: str, to: Iterable[float], attributes: Iterable[str] = ()) -> Move:
        return Move.of(await self._call("POST", "/v1/moves", json=_body(module, to, attributes)))

    async def get(self, move_id: str) -> Move:
        return Move.of(await self._call("GET", f"/v1/moves/{move_id}"))

    async def cancel(self, move_id: str) -> Move:
        return Move.of(await self._call("DELETE", f"/v1/moves/{move_id}"))

    async def state(self) -> State:
        return State.of(await self._call("GET", "/v1/state"))

    async def events(self, since: int | None = None) -> AsyncIterator[dict]:
        """The trace events as they happen (each with its ``seq``); ``since``
        replays what followed event ``since`` first (notify by push)."""
        import websockets
        ws_url = self.url.replace("http://", "ws://").replace("https://", "wss://") + "/v1/events"
        query = f"?token={self.token}" + (f"&since={since}" if since is not None else "")
        async with websockets.connect(ws_url + query, max_size=2 ** 20) as ws:
            async for text in ws:
                yield json.loads(text)

    async def close(self) -> None:
        try:
            await self._call("DELETE", f"/v1/sessions/{self.id}")
        finally:
            await self.http.aclose()

    async def __aenter__(self) -> AsyncClient:
        return self

    async def __aexit__(self, *exc) -> None:
        await self.close()
