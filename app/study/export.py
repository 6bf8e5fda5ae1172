"""Export a session's tables to CSV (stdlib) or Parquet (pyarrow, optional), plus its manifest as JSON.

Each table is one file: ticks, items, contacts, objects, hands, bend, inputs, events
(docs/study-data.md gives the columns and their units).  Values are written as SQLite holds
them; floats with `repr`, so a CSV read back gives exactly the numbers in the database.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

from app.study.store import SessionError, is_finished, open_session, read_manifest, rows

#: (file stem, query) for each exported table; ticks without the trace JSON column.
TABLES: tuple[tuple[str, str], ...] = (
    ("ticks", "SELECT tick, t, step, mono, focus, focus_kind, focus_part, a_bot, a_top, rules, gaze_mode, "
              "gaze_error_deg, gaze_x, gaze_y, gaze_z, pointer_x, pointer_y, pointer_z, held, digest "
              "FROM ticks ORDER BY tick"),
    ("items", "SELECT * FROM tick_items ORDER BY tick"),
    ("contacts", "SELECT * FROM tick_contacts ORDER BY tick"),
    ("objects", "SELECT * FROM tick_objects ORDER BY tick"),
    ("hands", "SELECT * FROM tick_hands ORDER BY tick"),
    ("bend", "SELECT * FROM tick_bend ORDER BY tick"),
    ("inputs", "SELECT tick, seq, t, action, args FROM inputs ORDER BY tick, seq"),
    ("events", "SELECT id, tick, t, mono, kind, subject, detail FROM events ORDER BY id"),
)
FORMATS = ("csv", "parquet")
#: Columns that hold numbers even where a session has none (typed so in Parquet, not as null).
FLOAT_COLUMNS = frozenset({"a_bot", "a_top", "familiarity", "surprise", "visible",
                           "gaze_error_deg", "target_x", "target_y", "target_z", "force",
                           "pressure", "x", "y", "z", "degrees"})
PARQUET_HINT = "parquet export needs the pyarrow package (pip install pyarrow); --format csv needs nothing"


class ExportError(Exception):
    """An export that cannot be made as asked (output exists, format unavailable)."""


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


def out_files(out: Path, fmt: str) -> list[Path]:
    """The files an export writes into `out`."""
    return [out / f"{stem}.{fmt}" for stem, _ in TABLES] + [out / "manifest.json"]


def export(session: str | Path, out: Path, fmt: str = "csv", force: bool = False) -> list[Path]:
    """Write every table of a session into folder `out`; refuses to overwrite unless `force`."""
    if fmt not in FORMATS:
        raise ExportError(f"--format {fmt!r}: expected one of {', '.join(FORMATS)}")
    pa = pq = None
    if fmt == "parquet":
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:
            raise ExportError(PARQUET_HINT) from None
    conn = open_session(session)
    try:
        if out.exists() and not out.is_dir():
            raise ExportError(f"{out}: exists and is not a folder")
        existing = [p for p in out_files(out, fmt) if p.exists()]
        if existing and not force:
            raise ExportError(f"{existing[0]}: already exists; use --force to overwrite")
        out.mkdir(parents=True, exist_ok=True)
        written = []
        for stem, sql in TABLES:
            names, data = rows(conn, sql)
            path = out / f"{stem}.{fmt}"
            if fmt == "csv":
                with path.open("w", newline="", encoding="utf-8") as handle:
                    writer = csv.writer(handle)
                    writer.writerow(names)
                    writer.writerows([_cell(v) for v in row] for row in data)
            else:
                columns = {}
                for i, name in enumerate(names):
                    values = [row[i] for row in data]
                    empty = all(v is None for v in values)
                    kind = (pa.float64() if name in FLOAT_COLUMNS else pa.string()) if empty else None  # type: ignore[union-attr]
                    columns[name] = pa.array(values, type=kind)  # type: ignore[union-attr]
                pq.write_table(pa.table(columns), path)  # type: ignore[union-attr]
            written.append(path)
        manifest = read_manifest(conn)
        manifest["finished"] = is_finished(conn)
        path = out / "manifest.json"
        path.write_text(json.dumps(manifest, indent=2) + "\n", encoding="utf-8")
        written.append(path)
        return written
    finally:
        conn.close()


def read_csv(path: Path) -> tuple[list[str], list[list[str]]]:
    """Header and rows of an exported CSV, as text."""
    with path.open(newline="", encoding="utf-8") as handle:
        reader = csv.reader(handle)
        header = next(reader)
        return header, list(reader)


def check_session_path(session: str | Path) -> None:
    """Raise SessionError early for a path that is not a session."""
    open_session(session).close()


__all__ = ["FORMATS", "TABLES", "ExportError", "SessionError", "export", "read_csv", "out_files"]
