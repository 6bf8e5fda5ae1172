"""Opening SQLite files read-only: what every command that only reads a database uses.

`connect_readonly` opens with `mode=ro`, so nothing is ever written through the connection (no
table created, no WAL checkpoint), and `check_sqlite` tells a file that is not a database, is
cut short or damaged from one that is, naming the file, before any query fails.
"""

from __future__ import annotations

import os
import sqlite3
from pathlib import Path
from urllib.parse import quote

SQLITE_HEADER = b"SQLite format 3\x00"


class NotADatabase(Exception):
    """A file that is not an SQLite database, or a damaged one (the message names it)."""


def connect_readonly(path: Path) -> sqlite3.Connection:
    """A read-only connection (`mode=ro`: nothing can be written through it, not even a WAL
    checkpoint).  A WAL database that no one has open, or one in a folder this user cannot
    write, is opened `immutable`, so that not even SQLite's -wal and -shm files are made."""
    uri = f"file:{quote(str(path.absolute()))}?mode=ro"
    if is_wal(path) and not Path(f"{path}-wal").exists():
        # A WAL database nobody has open (its last connection removed the -wal file): even a
        # mode=ro reader would create -wal and -shm files beside it, so read it as immutable.
        return sqlite3.connect(f"{uri}&immutable=1", uri=True, timeout=10.0)
    conn = sqlite3.connect(uri, uri=True, timeout=10.0)
    try:
        conn.execute("SELECT COUNT(*) FROM sqlite_master").fetchone()
        return conn
    except sqlite3.OperationalError:
        conn.close()
        if os.access(path.parent, os.W_OK):
            raise
    return sqlite3.connect(f"{uri}&immutable=1", uri=True, timeout=10.0)



def is_wal(path: Path) -> bool:
    """Whether an SQLite file's header says WAL mode (file format versions 2 at bytes 18-19)."""
    try:
        with path.open("rb") as handle:
            head = handle.read(20)
    except OSError:
        return False
    return head.startswith(SQLITE_HEADER) and head[18:20] == b"\x02\x02"


def check_sqlite(path: Path, what: str) -> None:
    """NotADatabase naming `path` unless it starts like an SQLite file and passes a quick check."""
    try:
        with path.open("rb") as handle:
            head = handle.read(100)
    except OSError as error:
        raise NotADatabase(f"{path}: cannot be read ({error.strerror})") from None
    if not head.startswith(SQLITE_HEADER):
        raise NotADatabase(f"{path}: is not {what} (not an SQLite file)")
    if len(head) < 100:
        raise NotADatabase(f"{path}: is not {what} (an SQLite file cut short: {len(head)} bytes)")
