"""Studies: protocols, recorded sessions, replay, export, videos and reports.

A study session wraps the runtime: a `RecordingDriver` writes down every input the
simulation consumes, a `SessionLogger` writes every tick's attention state and the events
derived from it to one SQLite database per session (`store.py`), and a `ReplayDriver`
plays the logged inputs back for bit-identical re-simulation.  The creature is never
reached into.  `commands.add_commands` puts the `study`, `export`, `replay`,
`render-video`, `report` and `sessions` commands on a command line.

`load_session(path)` gives a session's tables as pandas DataFrames (`frames.py`; pandas is
imported only when it is called).
"""

from typing import Any


def load_session(path: Any) -> dict[str, Any]:
    """A session's tables as a dict of pandas DataFrames (see `app.study.frames`)."""
    from app.study.frames import load_session as load

    return load(path)
