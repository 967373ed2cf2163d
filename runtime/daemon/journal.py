"""The daemon's journal: SQLite in WAL mode, one file in ``--data``.

What is in it: the world the daemon started from and its time origin
(``meta``), the trace (``events``, with their sequence numbers: the
WebSocket's ``seq``), the sessions (token hashes, leases, when they left)
and the last record of every request (``requests``: a client asking late
still gets its result). A request is acknowledged only after the
transaction that records it has committed.

With ``synchronous=NORMAL`` (the default) a commit in WAL mode survives a
crash of the process (kill -9) with nothing lost and costs tens of
microseconds; ``durable=True`` asks for ``synchronous=FULL``, which also
survives a power loss at the price of a flush per commit.

After a restart the daemon reads the world and the trace back and replays
the trace through the model's replay (tether.model.replay), so the state it
resumes from is checked by the same code as ``tether validate``.
"""

from __future__ import annotations

import asyncio
import json
import queue
import sqlite3
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from tether.model.errors import TetherError

SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS events (seq INTEGER PRIMARY KEY AUTOINCREMENT, t REAL NOT NULL, body TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS sessions (id TEXT PRIMARY KEY, token_hash TEXT NOT NULL, created REAL NOT NULL,
                                     lease_until REAL NOT NULL, left_at REAL, lease REAL NOT NULL);
CREATE TABLE IF NOT EXISTS requests (id TEXT PRIMARY KEY, session TEXT NOT NULL, body TEXT NOT NULL);
"""


class JournalError(TetherError):
    """The journal cannot be opened or does not belong to this world."""


@dataclass(frozen=True, slots=True)
class SessionRow:
    id: str
    token_hash: str
    created: float
    lease_until: float
    left_at: float | None
    lease: float


@dataclass
class Batch:
    """What one step of the daemon writes: events, request records, session rows."""

    events: list[dict] = field(default_factory=list)
    requests: list[tuple[str, str, dict]] = field(default_factory=list)
    sessions: list[SessionRow] = field(default_factory=list)


class _Transaction:
    """BEGIN ... COMMIT, or ROLLBACK on an exception. One class for every
    transaction: a class made per call would be cyclic garbage each time,
    which the collector would have to find (tens of ms at a time)."""

    __slots__ = ("db",)

    def __init__(self, db: sqlite3.Connection) -> None:
        self.db = db

    def __enter__(self) -> None:
        self.db.execute("BEGIN")

    def __exit__(self, kind, exc, tb) -> bool:
        self.db.execute("ROLLBACK" if kind else "COMMIT")
        return False


class Journal:
    """One SQLite file; every method commits what it writes before it returns."""

    FILE = "journal.sqlite"

    def __init__(self, data: Path | str, durable: bool = False) -> None:
        self.path = Path(data) / self.FILE
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.db = sqlite3.connect(self.path, isolation_level=None, check_same_thread=False)
            self.db.execute("PRAGMA journal_mode=WAL")
            self.db.execute(f"PRAGMA synchronous={'FULL' if durable else 'NORMAL'}")
            self.db.executescript(SCHEMA)
        except (OSError, sqlite3.Error) as exc:
            raise JournalError(f"cannot open the journal {self.path}: {exc}") from None

    def close(self) -> None:
        self.db.close()

    # --- meta -------------------------------------------------------------------

    def meta(self, key: str) -> str | None:
        row = self.db.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
        return row[0] if row else None

    def set_meta(self, **values: str) -> None:
        with _Transaction(self.db):
            self.db.executemany("INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)", values.items())

    # --- writing ------------------------------------------------------------------

    def commit(self, *batches: Batch, db: sqlite3.Connection | None = None) -> list[list[int]]:
        """Write the batches in one committed transaction (on ``db``, another
        connection to this file, if given); each batch's events' sequence numbers."""
        db = self.db if db is None else db
        with _Transaction(db):
            return [write(db, batch) for batch in batches]

    def connect(self, durable: bool) -> sqlite3.Connection:
        """A second connection to the same file (the writer thread's)."""
        db = sqlite3.connect(self.path, isolation_level=None, check_same_thread=False)
        db.execute(f"PRAGMA synchronous={'FULL' if durable else 'NORMAL'}")
        return db

    # --- reading --------------------------------------------------------------------

    def events(self, since: int = 0) -> list[tuple[int, dict]]:
        rows = self.db.execute("SELECT seq, body FROM events WHERE seq > ? ORDER BY seq", (since,)).fetchall()
        return [(seq, json.loads(body)) for seq, body in rows]

    def last_seq(self) -> int:
        row = self.db.execute("SELECT MAX(seq) FROM events").fetchone()
        return row[0] or 0

    def sessions(self) -> list[SessionRow]:
        return [SessionRow(*row) for row in
                self.db.execute("SELECT id, token_hash, created, lease_until, left_at, lease FROM sessions").fetchall()]

    def request(self, rid: str) -> tuple[str, dict] | None:
        row = self.db.execute("SELECT session, body FROM requests WHERE id = ?", (rid,)).fetchone()
        return (row[0], json.loads(row[1])) if row else None

    def requests_of(self, session: str) -> list[dict]:
        rows = self.db.execute("SELECT body FROM requests WHERE session = ? ORDER BY rowid", (session,)).fetchall()
        return [json.loads(body) for (body,) in rows]


def write(db: sqlite3.Connection, batch: Batch) -> list[int]:
    """Write one batch inside the caller's transaction; its events' sequence numbers."""
    seqs = []
    for ev in batch.events:
        cur = db.execute("INSERT INTO events (t, body) VALUES (?, ?)", (ev["t"], json.dumps(ev)))
        seqs.append(cur.lastrowid)
    db.executemany("INSERT OR REPLACE INTO requests (id, session, body) VALUES (?, ?, ?)",
                   [(rid, sid, json.dumps(body)) for rid, sid, body in batch.requests])
    db.executemany("INSERT OR REPLACE INTO sessions (id, token_hash, created, lease_until, left_at, lease) "
                   "VALUES (?, ?, ?, ?, ?, ?)",
                   [(s.id, s.token_hash, s.created, s.lease_until, s.left_at, s.lease) for s in batch.sessions])
    return seqs


class Writer:
    """Commits batches in the order given; each batch's future resolves (to
    its events' sequence numbers) once its transaction has committed.

    ``grouped=False`` (``synchronous=NORMAL``): each batch is committed at
    once on the caller's thread, which costs tens of microseconds; the
    future is done when :meth:`write` returns. ``grouped=True``
    (``--durable``, ``synchronous=FULL``): a writer thread commits
    everything that queued up meanwhile in one transaction, so one flush to
    the disk (milliseconds) acknowledges many batches, and the event loop
    never waits for the disk.
    """

    def __init__(self, journal: Journal, grouped: bool) -> None:
        self.journal, self.grouped = journal, grouped
        self.commits = 0
        self.batches = 0
        self.commit_times: list[float] = []      # s per commit, the last few thousand
        if grouped:
            self.queue: queue.SimpleQueue = queue.SimpleQueue()
            self.db = journal.connect(durable=True)
            self.thread = threading.Thread(target=self._run, name="tether-journal", daemon=True)
            self.thread.start()

    def write(self, batch: Batch) -> asyncio.Future:
        loop = asyncio.get_running_loop()
        fut = loop.create_future()
        if not self.grouped:
            began = time.perf_counter()
            [seqs] = self.journal.commit(batch)
            self._count(1, time.perf_counter() - began)
            fut.set_result(seqs)
        else:
            self.queue.put((batch, fut, loop))
        return fut

    def _count(self, batches: int, took: float) -> None:
        self.commits += 1
        self.batches += batches
        self.commit_times.append(took)
        if len(self.commit_times) > 4096:
            del self.commit_times[:2048]

    def _run(self) -> None:
        while True:
            first = self.queue.get()
            if first is None:
                return
            items = [first]
            stop = False
            while True:   # everything that queued up meanwhile goes in the same commit
                try:
                    nxt = self.queue.get_nowait()
                except queue.Empty:
                    break
                if nxt is None:
                    stop = True
                    break
                items.append(nxt)
            began = time.perf_counter()
            try:
                results = self.journal.commit(*(batch for batch, _, _ in items), db=self.db)
            except sqlite3.Error as exc:
                for _, fut, loop in items:
                    loop.call_soon_threadsafe(_fail, fut, JournalError(f"the journal could not commit: {exc}"))
            else:
                self._count(len(items), time.perf_counter() - began)
                for (_, fut, loop), seqs in zip(items, results):
                    loop.call_soon_threadsafe(_resolve, fut, seqs)
            if stop:
                return

    def close(self) -> None:
        """Commit what is queued, then stop the thread."""
        if self.grouped:
            self.queue.put(None)
            self.thread.join(timeout=10.0)
            self.db.close()

    def report(self) -> dict:
        s = sorted(self.commit_times)
        pick = (lambda q: s[min(len(s) - 1, int(q * (len(s) - 1)))] * 1e3) if s else (lambda q: None)
        return {"mode": "FULL, grouped on a writer thread" if self.grouped else "NORMAL",
                "commits": self.commits, "batches": self.batches,
                "commit_p50_ms": pick(0.5), "commit_p99_ms": pick(0.99)}


def _resolve(fut: asyncio.Future, seqs: list[int]) -> None:
    if not fut.done():
        fut.set_result(seqs)


def _fail(fut: asyncio.Future, exc: Exception) -> None:
    if not fut.done():
        fut.set_exception(exc)
