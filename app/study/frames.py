"""A session's tables as pandas DataFrames, for analysis in a notebook.

    from app.study import load_session
    tables = load_session("out/sessions/P01_20250101-120000")   # or its session.sqlite, or an export folder
    tables["ticks"].plot(x="t", y="a_top")

Each table has the columns `docs/study-data.md` describes, exactly as `export` writes them:
ticks, items, contacts, objects, hands, bend, inputs, events.  The database is opened
read-only; damaged rows are left out and named in every frame's `attrs["skipped"]`, and the
manifest is in `attrs["manifest"]`.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from app.study.export import TABLES, damaged_rows
from app.study.store import SessionError, database_path, open_session, read_manifest

NUMBER_COLUMNS = ("t", "mono", "a_bot", "a_top", "gaze_error_deg", "gaze_x", "gaze_y", "gaze_z", "pointer_x",
                     "pointer_y", "pointer_z", "x", "y", "z", "target_x", "target_y", "target_z", "force",
                     "pressure", "degrees")


def _pandas() -> Any:
    try:
        import pandas
    except ImportError:
        raise SessionError("load_session needs pandas (pip install pandas; it is in requirements.lock)") from None
    return pandas


def load_session(path: str | Path) -> dict[str, Any]:
    """Every table of a session (folder, session.sqlite, or a folder `export` wrote) as a
    dict of pandas DataFrames keyed by table name."""
    pd = _pandas()
    folder = Path(path)
    if folder.is_dir() and (folder / "manifest.json").exists() and not (folder / "session.sqlite").exists():
        return _from_export(pd, folder)
    conn = open_session(path)
    source = str(database_path(path))
    try:
        skipped = damaged_rows(conn, source)
        manifest = read_manifest(conn, source, skipped)
        frames = {}
        for stem, sql in TABLES:
            frames[stem] = _typed(pd.read_sql_query(sql, conn))
    finally:
        conn.close()
    for frame in frames.values():
        frame.attrs.update(manifest=manifest, skipped=list(skipped))
    return frames


def _from_export(pd: Any, folder: Path) -> dict[str, Any]:
    """The tables of an export folder (CSV or Parquet, whichever is there)."""
    manifest = json.loads((folder / "manifest.json").read_text(encoding="utf-8"))
    frames = {}
    for stem, _ in TABLES:
        if (folder / f"{stem}.parquet").exists():
            frames[stem] = _typed(pd.read_parquet(folder / f"{stem}.parquet"))
        elif (folder / f"{stem}.csv").exists():
            frames[stem] = _typed(pd.read_csv(folder / f"{stem}.csv", keep_default_na=False, na_values=[""]))
        else:
            raise SessionError(f"{folder}: has no {stem}.csv or {stem}.parquet; not a complete export")
        frames[stem].attrs.update(manifest=manifest, skipped=list(manifest.get("skipped", [])))
    return frames


def _typed(frame: Any) -> Any:
    """Number columns as floats even where a table has none (all empty reads as objects); a missing
    text value is None, whichever file it came from."""
    for column in frame.columns:
        if column in NUMBER_COLUMNS:
            frame[column] = frame[column].astype("float64")
        elif frame[column].dtype.kind not in "iub" and not (frame[column].dtype.kind == "f"
                                                            and frame[column].notna().any()):
            values = frame[column].astype(object)
            frame[column] = values.where(values.notna(), None)
    return frame
