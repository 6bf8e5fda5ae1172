"""Export a session's tables to CSV (stdlib) or Parquet (pyarrow, optional), plus its manifest as JSON.

Each table is one file: ticks, items, contacts, objects, hands, bend, inputs, events
(docs/study-data.md gives the columns and their units).  Values are written as SQLite holds
them; floats with `repr`, so a CSV read back gives exactly the numbers in the database.
"""

from __future__ import annotations

import csv
import json
import sqlite3
from pathlib import Path
from typing import Any

from app.atomic import existing_ancestor, whole_folder
from app.study.store import SessionError, database_path, is_finished, open_session, read_manifest, rows

#: Ticks whose trace is valid JSON; the views below read only these, so a damaged row is skipped
#: (and noted) instead of failing the whole table.
INTACT = "tick IN (SELECT tick FROM ticks WHERE json_valid(trace))"
#: (file stem, query) for each exported table; ticks without the trace JSON column.
TABLES: tuple[tuple[str, str], ...] = (
    ("ticks", "SELECT tick, t, step, mono, focus, focus_kind, focus_part, a_bot, a_top, rules, gaze_mode, "
              "gaze_error_deg, gaze_x, gaze_y, gaze_z, pointer_x, pointer_y, pointer_z, held, digest "
              f"FROM ticks WHERE {INTACT} AND json_valid(rules) ORDER BY tick"),
    ("items", f"SELECT * FROM tick_items WHERE {INTACT} ORDER BY tick"),
    ("contacts", f"SELECT * FROM tick_contacts WHERE {INTACT} ORDER BY tick"),
    ("objects", f"SELECT * FROM tick_objects WHERE {INTACT} ORDER BY tick"),
    ("hands", f"SELECT * FROM tick_hands WHERE {INTACT} ORDER BY tick"),
    ("bend", f"SELECT * FROM tick_bend WHERE {INTACT} ORDER BY tick"),
    ("inputs", "SELECT tick, seq, t, action, args FROM inputs WHERE json_valid(args) ORDER BY tick, seq"),
    ("events", "SELECT id, tick, t, mono, kind, subject, detail FROM events WHERE json_valid(detail) ORDER BY id"),
)
#: Rows a damaged session holds that the export leaves out: (table, row key, column, query).
DAMAGED = (
    ("ticks", "tick", "trace", "SELECT tick FROM ticks WHERE NOT json_valid(trace) ORDER BY tick"),
    ("ticks", "tick", "rules", "SELECT tick FROM ticks WHERE json_valid(trace) AND NOT json_valid(rules) "
                               "ORDER BY tick"),
    ("inputs", "tick, seq", "args", "SELECT tick || ', ' || seq FROM inputs WHERE NOT json_valid(args) "
                                    "ORDER BY tick, seq"),
    ("events", "id", "detail", "SELECT id FROM events WHERE NOT json_valid(detail) ORDER BY id"),
)
SKIPPED_FILE = "skipped.txt"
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
    """The files an export writes into `out` (and `skipped.txt` when rows were damaged)."""
    return [out / f"{stem}.{fmt}" for stem, _ in TABLES] + [out / "manifest.json"]


def damaged_rows(conn: sqlite3.Connection, source: str) -> list[str]:
    """One line per row of a session that cannot be read: the file, the table, the row, the column."""
    notes = []
    for table, key, column, sql in DAMAGED:
        try:
            found = [r[0] for r in conn.execute(sql)]
        except sqlite3.DatabaseError as error:
            notes.append(f"{source}: table {table}: cannot be read ({error})")
            continue
        notes += [f"{source}: table {table}, row {key} = {r}: {column} is not valid JSON; row skipped" for r in found]
    return notes


def export(session: str | Path, out: Path, fmt: str = "csv", force: bool = False) -> list[Path]:
    """Write every table of a session into folder `out`; refuses to overwrite unless `force`.

    Everything is written into a staging folder and moved into `out` only when complete, so a
    failed export leaves nothing.  Damaged rows are skipped and noted, one line each, in
    `skipped.txt` (then among the files returned) and the exported manifest's `skipped`."""
    if fmt not in FORMATS:
        raise ExportError(f"--format {fmt!r}: expected one of {', '.join(FORMATS)}")
    pa = pq = None
    if fmt == "parquet":
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:
            raise ExportError(PARQUET_HINT) from None
    if out.exists() and not out.is_dir():
        raise ExportError(f"{out}: exists and is not a folder")
    try:
        existing_ancestor(out)
    except NotADirectoryError as error:
        raise ExportError(f"{out}: cannot be made, {error.filename} is a file, not a folder") from None
    existing = [p for p in out_files(out, fmt) + [out / SKIPPED_FILE] if p.exists()]
    if existing and not force:
        raise ExportError(f"{existing[0]}: already exists; use --force to overwrite")
    conn = open_session(session)
    source = str(database_path(session))
    try:
        skipped = damaged_rows(conn, source)
        manifest = read_manifest(conn, source, skipped)
        manifest["finished"] = is_finished(conn)
        with whole_folder(out) as staging:
            names_of: dict[str, Path] = {}
            for stem, sql in TABLES:
                try:
                    names, data = rows(conn, sql)
                except sqlite3.DatabaseError as error:
                    skipped.append(f"{source}: table {stem}: cannot be read ({error}); not exported")
                    continue
                path = staging / f"{stem}.{fmt}"
                names_of[stem] = out / path.name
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
            manifest["skipped"] = skipped
            (staging / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n", encoding="utf-8")
            written = list(names_of.values()) + [out / "manifest.json"]
            if skipped:
                (staging / SKIPPED_FILE).write_text("\n".join(skipped) + "\n", encoding="utf-8")
                written.append(out / SKIPPED_FILE)
        return written
    finally:
        conn.close()


def read_csv(path: Path) -> tuple[list[str], list[list[str]]]:
    """Header and rows of an exported CSV, as text."""
    with path.open(newline="", encoding="utf-8") as handle:
        reader = csv.reader(handle)
        header = next(reader)
        return header, list(reader)


__all__ = ["FORMATS", "TABLES", "ExportError", "SessionError", "export", "read_csv", "out_files"]
