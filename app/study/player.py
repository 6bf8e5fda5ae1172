"""What watching a recorded session needs besides its re-simulation: snapshots packed for keeping
(~5 kB each), the session's landmarks to jump to, the playback speeds and a title.

The sims that play a session are `app.host.remote_replay.ReplaySim` (the window) and
`app.host.local.PlaybackSim` (`render-video`); nothing here reaches into a creature: the
snapshots are the runtime's own.
"""

from __future__ import annotations

import json
import pickle
import sqlite3
import zlib
from dataclasses import dataclass
from pathlib import Path

from app.runtime import Snapshot
from app.study.replay import Replay
from app.study.store import open_session

#: Playback speeds the panel offers (and [ / ] step through).
SPEEDS = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0)
#: Events the replay panel lists to jump to.
LISTED_EVENTS = ("marker", "schedule", "pause", "resume", "grab", "release", "spawn", "end")


def pack(snapshot: Snapshot) -> bytes:
    """A snapshot as compressed bytes (what the replay process sends and the window keeps)."""
    return zlib.compress(pickle.dumps(snapshot, protocol=pickle.HIGHEST_PROTOCOL), 1)


def unpack(data: bytes) -> Snapshot:
    """The snapshot back from `pack`."""
    return pickle.loads(zlib.decompress(data))


@dataclass(frozen=True)
class SessionEvent:
    """One event of the recorded session, for the panel's jump list."""

    t: float
    kind: str
    text: str


def session_events(path: Path) -> list[SessionEvent]:
    """The session's markers, schedule steps and other landmarks, in time order."""
    conn = open_session(path)
    try:
        rows = conn.execute("SELECT t, kind, subject FROM events ORDER BY t, id").fetchall()
    except sqlite3.DatabaseError:
        rows = []
    finally:
        conn.close()
    return [SessionEvent(float(t), kind, subject or "") for t, kind, subject in rows if kind in LISTED_EVENTS]


def manifest_title(replay: Replay) -> str:
    """A one-line description of the session for the window title and the panel."""
    m = replay.manifest
    return f"{m.get('session_id', replay.path.name)}: participant {m.get('participant')}, protocol " \
           f"{(m.get('protocol') or {}).get('name')}, {json.dumps(m.get('device'))[1:-1]}"
