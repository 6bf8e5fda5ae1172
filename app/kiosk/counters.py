"""Anonymous operation counters, aggregated per hour in SQLite.

Only counts and seconds are kept, per UTC hour: no positions, no timestamps finer than the
hour, no input traces, nothing that could identify a visitor.  Counts are held in memory and
added to the hour's row every `flush_every` seconds; rows older than the retention are deleted,
so the file stays small (one row per hour).
"""

from __future__ import annotations

import sqlite3
import time
from collections.abc import Callable
from datetime import UTC, datetime, timedelta
from pathlib import Path

from app.settings import SettingsError

#: Every counter, in display order: (column, what it counts).
FIELDS = (
    ("uptime_s", "seconds the exhibit ran"),
    ("touches", "touches of the creature by the hand"),
    ("grabs", "apples picked up"),
    ("throws", "apples thrown"),
    ("sessions", "estimated visitor sessions (interaction bursts separated by a pause)"),
    ("idle_resets", "scene resets after nobody interacted"),
    ("operator_resets", "scene resets from the operator menu"),
    ("instability_resets", "repairs after the simulation misbehaved"),
    ("objects_lost", "scene resets because an apple left the room"),
    ("device_disconnects", "input devices unplugged or lost"),
    ("restarts", "starts of the kiosk program"),
)
NAMES = tuple(name for name, _ in FIELDS)


def hour_key(when: float) -> str:
    """The UTC hour of a Unix time, as 'YYYY-MM-DDTHH'."""
    return datetime.fromtimestamp(when, UTC).strftime("%Y-%m-%dT%H")


class Counters:
    """In-memory counts, flushed into hourly rows of a SQLite file."""

    def __init__(self, path: Path, retention_days: int = 400, clock: Callable[[], float] = time.time) -> None:
        self.path = path
        self.retention_days = retention_days
        self.clock = clock
        path.parent.mkdir(parents=True, exist_ok=True)
        self._db = sqlite3.connect(str(path))
        columns = ", ".join(f"{n} REAL NOT NULL DEFAULT 0" for n in NAMES)
        try:
            self._db.execute(f"CREATE TABLE IF NOT EXISTS hourly (hour TEXT PRIMARY KEY, {columns})")
            self._db.commit()
            found = {r[1] for r in self._db.execute("PRAGMA table_info(hourly)")}
        except sqlite3.DatabaseError as error:
            self._db.close()
            raise SettingsError(str(path), "counters.db", f"cannot be used as the counters database ({error})") \
                from None
        if not set(NAMES) <= found:
            self._db.close()
            raise SettingsError(str(path), "counters.db", "holds a table 'hourly' that is not the counters' "
                                "(another program's file?); give the counters a file of their own")
        self.pending: dict[str, float] = dict.fromkeys(NAMES, 0.0)
        self._uptime_from = self.clock()

    def add(self, name: str, amount: float = 1.0) -> None:
        """Count an event (KeyError for an unknown counter: a programming error)."""
        if name not in self.pending:
            raise KeyError(f"unknown counter {name!r}")
        self.pending[name] += amount

    def flush(self) -> None:
        """Add the pending counts and the uptime since the last flush to this hour's row; prune old rows."""
        now = self.clock()
        self.pending["uptime_s"] += max(now - self._uptime_from, 0.0)
        self._uptime_from = now
        values = [self.pending[n] for n in NAMES]
        names = ", ".join(NAMES)
        marks = ", ".join("?" for _ in NAMES)
        update = ", ".join(f"{n} = {n} + excluded.{n}" for n in NAMES)
        with self._db:
            self._db.execute(f"INSERT INTO hourly (hour, {names}) VALUES (?, {marks}) "
                             f"ON CONFLICT(hour) DO UPDATE SET {update}", [hour_key(now), *values])
            cutoff = hour_key((datetime.fromtimestamp(now, UTC) - timedelta(days=self.retention_days)).timestamp())
            self._db.execute("DELETE FROM hourly WHERE hour < ?", (cutoff,))
        self.pending = dict.fromkeys(NAMES, 0.0)

    def totals(self, since_hour: str | None = None) -> dict[str, float]:
        """Sums over the stored hours (from `since_hour` on), plus what is not yet flushed."""
        query = "SELECT " + ", ".join(f"COALESCE(SUM({n}), 0)" for n in NAMES) + " FROM hourly"
        args: tuple[str, ...] = ()
        if since_hour is not None:
            query += " WHERE hour >= ?"
            args = (since_hour,)
        row = self._db.execute(query, args).fetchone()
        return {n: float(v) + self.pending[n] for n, v in zip(NAMES, row, strict=True)}

    def hours(self) -> list[tuple[str, dict[str, float]]]:
        """Every stored hourly row, oldest first."""
        rows = self._db.execute("SELECT hour, " + ", ".join(NAMES) + " FROM hourly ORDER BY hour").fetchall()
        return [(r[0], dict(zip(NAMES, (float(v) for v in r[1:]), strict=True))) for r in rows]

    def close(self, flush: bool = True) -> None:
        """Flush (unless only reading) and close the file."""
        if flush:
            self.flush()
        self._db.close()


def read_counters(path: Path) -> tuple[dict[str, float], list[tuple[str, dict[str, float]]]]:
    """(totals, hourly rows) of a counters database, opened read-only so that reading it never
    writes (not even a table into some other database given by mistake); NotADatabase names the
    file when it is not a counters database or is damaged."""
    from app.readonly_db import NotADatabase, check_sqlite, connect_readonly

    what = "a counters database"
    check_sqlite(path, what)
    try:
        conn = connect_readonly(path)
    except sqlite3.DatabaseError as error:
        raise NotADatabase(f"{path}: is not {what}, or it is damaged ({error})") from None
    try:
        columns = {r[1] for r in conn.execute("PRAGMA table_info(hourly)")}
        missing = [n for n in ("hour", *NAMES) if n not in columns]
        if missing:
            raise NotADatabase(f"{path}: is not {what} (no table hourly with columns "
                               f"{', '.join(missing[:3])}{', ...' if len(missing) > 3 else ''})")
        row = conn.execute("SELECT " + ", ".join(f"COALESCE(SUM({n}), 0)" for n in NAMES) + " FROM hourly").fetchone()
        totals = {n: float(v) for n, v in zip(NAMES, row, strict=True)}
        hours = [(str(r[0]), dict(zip(NAMES, (float(v) for v in r[1:]), strict=True)))
                 for r in conn.execute("SELECT hour, " + ", ".join(NAMES) + " FROM hourly ORDER BY hour")]
    except sqlite3.DatabaseError as error:
        raise NotADatabase(f"{path}: is not {what}, or it is damaged ({error})") from None
    except (TypeError, ValueError) as error:
        raise NotADatabase(f"{path}: holds values that are not counts ({error})") from None
    finally:
        conn.close()
    return totals, hours


def format_stats(totals: dict[str, float], hours: int | None = None) -> str:
    """The counters as aligned text lines, for `vcreature kiosk-stats`."""
    lines = [f"vcreature exhibit counters ({'all stored hours' if hours is None else f'{hours} rows'})"]
    for name, what in FIELDS:
        value = totals.get(name, 0.0)
        shown = f"{value / 3600:.1f} h" if name == "uptime_s" else f"{int(round(value))}"
        lines.append(f"  {name:<20} {shown:>10}  {what}")
    return "\n".join(lines)
