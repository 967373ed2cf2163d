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

import json
import sqlite3
from collections.abc import Iterable
from dataclasses import dataclass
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
        with self._transaction():
            self.db.executemany("INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)", values.items())

    # --- writing ------------------------------------------------------------------

    def record(self, events: Iterable[dict] = (), requests: Iterable[tuple[str, str, dict]] = (),
               sessions: Iterable[SessionRow] = ()) -> list[int]:
        """Append events, and write request and session records, in one
        committed transaction; the events' sequence numbers."""
        seqs = []
        with self._transaction():
            for ev in events:
                cur = self.db.execute("INSERT INTO events (t, body) VALUES (?, ?)", (ev["t"], json.dumps(ev)))
                seqs.append(cur.lastrowid)
            self.db.executemany("INSERT OR REPLACE INTO requests (id, session, body) VALUES (?, ?, ?)",
                                [(rid, sid, json.dumps(body)) for rid, sid, body in requests])
            self.db.executemany("INSERT OR REPLACE INTO sessions (id, token_hash, created, lease_until, left_at, lease) "
                                "VALUES (?, ?, ?, ?, ?, ?)",
                                [(s.id, s.token_hash, s.created, s.lease_until, s.left_at, s.lease) for s in sessions])
        return seqs

    def _transaction(self):
        db = self.db

        class _Tx:
            def __enter__(self):
                db.execute("BEGIN")

            def __exit__(self, kind, exc, tb):
                db.execute("ROLLBACK" if kind else "COMMIT")
                return False
        return _Tx()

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
