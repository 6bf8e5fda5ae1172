"""One SQLite database per session: the schema, the writer thread, and reading sessions back.

The database runs in WAL mode and is written by one thread that drains a queue and commits
at least every `COMMIT_EVERY` seconds, so the simulation never waits on the disk and a
killed process (SIGKILL) loses at most the last fraction of a second: WAL commits survive
a process crash.  A session is finished when its `events` table has an `end` row; one
without it was cut off and can be closed (`close_session`) and exported as it stands.
"""

from __future__ import annotations

import json
import queue
import sqlite3
import threading
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from app.readonly_db import connect_readonly

SCHEMA_VERSION = 1
DB_NAME = "session.sqlite"
COMMIT_EVERY = 0.25

SCHEMA = """
CREATE TABLE IF NOT EXISTS manifest (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS ticks (
    tick INTEGER PRIMARY KEY, t REAL NOT NULL, step INTEGER NOT NULL, mono REAL NOT NULL,
    focus TEXT, focus_kind TEXT, focus_part TEXT, a_bot REAL, a_top REAL, rules TEXT NOT NULL,
    gaze_mode TEXT, gaze_error_deg REAL, gaze_x REAL, gaze_y REAL, gaze_z REAL,
    pointer_x REAL, pointer_y REAL, pointer_z REAL, held TEXT, digest TEXT NOT NULL, trace TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS inputs (
    tick INTEGER NOT NULL, seq INTEGER NOT NULL, t REAL NOT NULL, action TEXT NOT NULL, args TEXT NOT NULL,
    PRIMARY KEY (tick, seq));
CREATE TABLE IF NOT EXISTS events (
    id INTEGER PRIMARY KEY AUTOINCREMENT, tick INTEGER NOT NULL, t REAL NOT NULL, mono REAL NOT NULL,
    kind TEXT NOT NULL, subject TEXT, detail TEXT NOT NULL);
CREATE INDEX IF NOT EXISTS events_kind ON events (kind);
CREATE VIEW IF NOT EXISTS tick_items AS
    SELECT ticks.tick AS tick, ticks.t AS t, json_extract(j.value, '$.name') AS name,
           json_extract(j.value, '$.kind') AS kind, json_extract(j.value, '$.part') AS part,
           json_extract(j.value, '$.a_bot') AS a_bot, json_extract(j.value, '$.a_top') AS a_top,
           json_extract(j.value, '$.familiarity') AS familiarity,
           json_extract(j.value, '$.surprise') AS surprise, json_extract(j.value, '$.visible') AS visible
    FROM ticks, json_each(ticks.trace, '$.items') AS j;
CREATE VIEW IF NOT EXISTS tick_contacts AS
    SELECT ticks.tick AS tick, ticks.t AS t, json_extract(j.value, '$.part') AS part,
           json_extract(j.value, '$.other') AS other, json_extract(j.value, '$.force') AS force,
           json_extract(j.value, '$.pressure') AS pressure
    FROM ticks, json_each(ticks.trace, '$.contacts') AS j;
CREATE VIEW IF NOT EXISTS tick_objects AS
    SELECT ticks.tick AS tick, ticks.t AS t, j.key AS name, json_extract(j.value, '$[0]') AS x,
           json_extract(j.value, '$[1]') AS y, json_extract(j.value, '$[2]') AS z
    FROM ticks, json_each(ticks.trace, '$.objects') AS j;
CREATE VIEW IF NOT EXISTS tick_hands AS
    SELECT ticks.tick AS tick, ticks.t AS t, j.key AS hand, json_extract(j.value, '$[0]') AS x,
           json_extract(j.value, '$[1]') AS y, json_extract(j.value, '$[2]') AS z,
           json_extract(ticks.trace, '$.reach_targets.' || j.key || '[0]') AS target_x,
           json_extract(ticks.trace, '$.reach_targets.' || j.key || '[1]') AS target_y,
           json_extract(ticks.trace, '$.reach_targets.' || j.key || '[2]') AS target_z
    FROM ticks, json_each(ticks.trace, '$.hands') AS j;
CREATE VIEW IF NOT EXISTS tick_bend AS
    SELECT ticks.tick AS tick, ticks.t AS t, j.key AS joint, j.value AS degrees
    FROM ticks, json_each(ticks.trace, '$.bend') AS j;
"""

TICK_COLUMNS = ("tick", "t", "step", "mono", "focus", "focus_kind", "focus_part", "a_bot", "a_top", "rules",
                "gaze_mode", "gaze_error_deg", "gaze_x", "gaze_y", "gaze_z", "pointer_x", "pointer_y",
                "pointer_z", "held", "digest", "trace")
INSERT_TICK = f"INSERT INTO ticks ({', '.join(TICK_COLUMNS)}) VALUES ({', '.join('?' * len(TICK_COLUMNS))})"
INSERT_INPUT = "INSERT INTO inputs (tick, seq, t, action, args) VALUES (?, ?, ?, ?, ?)"
INSERT_EVENT = "INSERT INTO events (tick, t, mono, kind, subject, detail) VALUES (?, ?, ?, ?, ?, ?)"
INSERT_MANIFEST = "INSERT OR REPLACE INTO manifest (key, value) VALUES (?, ?)"


class SessionError(Exception):
    """A session path that is not a session, or a session that cannot be used as asked."""


def connect(path: Path) -> sqlite3.Connection:
    """A connection in WAL mode with the schema in place."""
    conn = sqlite3.connect(str(path), timeout=10.0)
    conn.execute("PRAGMA journal_mode=WAL")
    conn.execute("PRAGMA synchronous=NORMAL")
    conn.executescript(SCHEMA)
    return conn


def create_database(path: Path, manifest: dict[str, Any]) -> None:
    """A new session database with its manifest committed before the first tick."""
    if path.exists():
        raise SessionError(f"{path}: already exists; a session is never written over")
    conn = connect(path)
    with conn:
        conn.executemany(INSERT_MANIFEST, [(k, json.dumps(v)) for k, v in manifest.items()])
    conn.close()


#: Rows per INSERT statement (SQLite allows 32766 parameters: 21 columns x 500 rows stay under).
ROWS_PER_STATEMENT = 500


def insert_rows(conn: sqlite3.Connection, sql: str, rows: Sequence[tuple[Any, ...]]) -> None:
    """Insert `rows` with one multi-row statement per ROWS_PER_STATEMENT rows rather than one per
    row: the sqlite3 module lets go of the GIL for every statement it runs, and each time it
    wants it back the simulation's thread is made to stop, so fewer statements disturb it less."""
    head, _, values = sql.partition(" VALUES ")
    for start in range(0, len(rows), ROWS_PER_STATEMENT):
        chunk = rows[start:start + ROWS_PER_STATEMENT]
        conn.execute(f"{head} VALUES {', '.join([values] * len(chunk))}", [v for row in chunk for v in row])


class Writer:
    """The writer thread: rows queued from the simulation, committed at least every `commit_every` s."""

    def __init__(self, path: Path, commit_every: float = COMMIT_EVERY) -> None:
        self.path = path
        self.commit_every = commit_every
        self.queue: queue.Queue[list[tuple[str, Sequence[tuple[Any, ...]]]] | None] = queue.Queue()
        self.error: BaseException | None = None
        self.commits = 0
        self._ready = threading.Event()
        self._thread = threading.Thread(target=self._run, name="session-writer", daemon=True)
        self._thread.start()
        self._ready.wait()
        self._check()

    def put(self, batch: list[tuple[str, Sequence[tuple[Any, ...]]]]) -> None:
        """Queue (statement, rows) pairs, written in order (never blocks on the disk)."""
        self._check()
        self.queue.put(batch)

    def close(self) -> None:
        """Write everything queued, commit and stop the thread."""
        self.queue.put(None)
        self._thread.join()
        self._check()

    def _check(self) -> None:
        if self.error is not None:
            raise SessionError(f"{self.path}: the session database could not be written ({self.error})")

    def _run(self) -> None:
        try:
            conn = connect(self.path)
        except BaseException as error:  # noqa: BLE001 - reported to the simulation thread
            self.error = error
            self._ready.set()
            return
        self._ready.set()
        # Rows wait here until the commit that saves them, each table's in one statement then:
        # every SQLite call lets go of the GIL, and taking it back stops the simulation's thread.
        pending: dict[str, list[tuple[Any, ...]]] = {}
        last = time.monotonic()
        try:
            while True:
                try:
                    item = self.queue.get(timeout=self.commit_every / 4)
                except queue.Empty:
                    item = []
                if item is None:
                    break
                for sql, rows in item:
                    if rows:
                        pending.setdefault(sql, []).extend(rows)
                if pending and time.monotonic() - last >= self.commit_every:
                    self._save(conn, pending)
                    last = time.monotonic()
            self._save(conn, pending)
        except BaseException as error:  # noqa: BLE001 - reported to the simulation thread
            self.error = error
        finally:
            conn.close()

    def _save(self, conn: sqlite3.Connection, pending: dict[str, list[tuple[Any, ...]]]) -> None:
        """Insert the waiting rows, in the order their tables first came, and commit them."""
        for sql, rows in pending.items():
            insert_rows(conn, sql, rows)
        pending.clear()
        conn.commit()
        self.commits += 1


# -- reading sessions back -------------------------------------------------------------------
@dataclass(frozen=True)
class SessionInfo:
    """One session on disk, as `sessions` lists it."""

    path: Path
    session_id: str
    participant: str
    protocol: str
    start_wall: str
    ticks: int
    last_t: float
    finished: bool
    end_reason: str | None
    complete: bool = False  # ended by reaching the protocol's duration (not stopped, closed or killed)


def database_path(session: str | Path) -> Path:
    """A session folder or its database file to the database file; SessionError if neither."""
    path = Path(session)
    if path.is_dir():
        path = path / DB_NAME
    if not path.exists():
        raise SessionError(f"{session}: no such session (expected a session folder holding {DB_NAME}, "
                           "or the database file)")
    try:
        with path.open("rb") as handle:
            head = handle.read(16)
    except OSError as error:
        raise SessionError(f"{session}: cannot be read ({error.strerror})") from None
    if head != b"SQLite format 3\x00":
        raise SessionError(f"{path}: is not a session database (not an SQLite file)")
    return path


def open_session(session: str | Path, write: bool = False) -> sqlite3.Connection:
    """An open connection to an existing session database (checked to be one); read-only
    unless `write` (only closing a cut-off session writes)."""
    path = database_path(session)
    try:
        conn = sqlite3.connect(str(path), timeout=10.0) if write else connect_readonly(path)
        tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type IN ('table', 'view')")}
    except sqlite3.DatabaseError as error:
        raise SessionError(f"{path}: is not a session database, or it is damaged ({error})") from None
    missing = {"manifest", "ticks", "inputs", "events"} - tables
    if missing:
        conn.close()
        raise SessionError(f"{path}: is not a session database (no {', '.join(sorted(missing))} table)")
    return conn


def read_manifest(conn: sqlite3.Connection, source: str = "session",
                  skipped: list[str] | None = None) -> dict[str, Any]:
    """The manifest as a dict of its JSON values.  A value that is not JSON is a SessionError
    naming the database, the table and the key; with `skipped`, it is left out and noted there."""
    out: dict[str, Any] = {}
    for key, value in conn.execute("SELECT key, value FROM manifest"):
        try:
            out[key] = json.loads(value)
        except (TypeError, ValueError):
            note = f"{source}: table manifest, key {key!r}: the value is not valid JSON"
            if skipped is None:
                raise SessionError(f"{note}; the session is damaged") from None
            skipped.append(note)
    return out


def database_name(conn: sqlite3.Connection) -> str:
    """The file a connection reads (for messages)."""
    row = conn.execute("PRAGMA database_list").fetchone()
    return str(row[2]) if row and row[2] else "session"


def is_finished(conn: sqlite3.Connection) -> bool:
    """Whether the session has its end row."""
    return conn.execute("SELECT 1 FROM events WHERE kind = 'end' LIMIT 1").fetchone() is not None


def session_info(path: Path) -> SessionInfo:
    """What `sessions` shows of one session."""
    conn = open_session(path)
    try:
        m = read_manifest(conn, str(database_path(path)), [])
        count, last_t = conn.execute("SELECT COUNT(*), MAX(t) FROM ticks").fetchone()
        end = conn.execute("SELECT detail FROM events WHERE kind = 'end' ORDER BY id DESC LIMIT 1").fetchone()
    finally:
        conn.close()
    detail = json.loads(end[0]) if end else {}
    db = database_path(path)
    return SessionInfo(db.parent, str(m.get("session_id", db.parent.name)), str(m.get("participant", "?")),
                       str(m.get("protocol", {}).get("name", "?")), str(m.get("start_wall", "?")),
                       int(count), float(last_t or 0.0), end is not None, detail.get("reason"),
                       bool(detail.get("complete", False)))


def find_sessions(root: Path) -> list[SessionInfo]:
    """Every session folder directly under `root`, oldest first (unreadable ones skipped)."""
    if not root.is_dir():
        return []
    out = []
    for child in sorted(root.iterdir()):
        if (child / DB_NAME).exists():
            try:
                out.append(session_info(child))
            except (SessionError, sqlite3.DatabaseError, ValueError, TypeError, AttributeError) as error:
                out.append(SessionInfo(child, child.name, "?", "?", "?", 0, 0.0, False, f"unreadable: {error}"))
    return out


def close_session(session: str | Path, reason: str = "closed after the run was cut off") -> bool:
    """Write the end row of an unfinished session; False if it was already finished."""
    conn = open_session(session, write=True)
    try:
        if is_finished(conn):
            return False
        row = conn.execute("SELECT tick, t FROM ticks ORDER BY tick DESC LIMIT 1").fetchone() or (0, 0.0)
        try:
            _write_end(conn, row, reason)
        except sqlite3.DatabaseError as error:
            raise SessionError(f"{database_path(session)}: cannot be closed ({error}); it can still be exported "
                               "as it is") from None
        return True
    finally:
        conn.close()


def _write_end(conn: sqlite3.Connection, row: tuple[int, float], reason: str) -> None:
    """The end row and the manifest's end keys, in one transaction."""
    with conn:
        conn.execute(INSERT_EVENT, (row[0], row[1], time.monotonic(), "end", reason,
                                    json.dumps({"reason": reason, "ticks": row[0], "complete": False})))
        conn.execute(INSERT_MANIFEST, ("end_wall", json.dumps(wall_now())))
        conn.execute(INSERT_MANIFEST, ("end_reason", json.dumps(reason)))


def wall_now() -> str:
    """The wall clock now, ISO 8601 in UTC with microseconds."""
    from datetime import UTC, datetime

    return datetime.now(UTC).isoformat(timespec="microseconds")


def rows(conn: sqlite3.Connection, sql: str, args: Iterable[Any] = ()) -> tuple[list[str], list[tuple[Any, ...]]]:
    """Column names and rows of a query."""
    cursor = conn.execute(sql, tuple(args))
    return [d[0] for d in cursor.description], cursor.fetchall()
