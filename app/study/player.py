"""Watching a recorded session: the exhibit window plays its re-simulation with seeking, pause
and speed control; `render-video` draws its frames with the same window code offscreen.

A replay process re-simulates the session from its manifest and logged inputs as fast as it
runs and sends every tick's snapshot (pickled and zlib-compressed, ~5 kB) to the window,
which keeps them all: playing, pausing, changing speed and seeking backwards are then
instant, and seeking forwards waits only for ticks not simulated yet (a replay runs 2-3x
faster than real time, so it stays ahead of playback at 1x and 2x).  `PlaybackSim` is the
sim interface the window draws from, fed by whoever has the snapshots; `ReplaySim` adds the
play head over the replay process's ticks.  Nothing here reaches into a creature: the
snapshots are the runtime's own.
"""

from __future__ import annotations

import json
import multiprocessing
import pickle
import sqlite3
import zlib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from app.config import Config, config_from_dict
from app.devices.mouse import MouseDriver
from app.physics import Physics
from app.runtime import Snapshot
from app.study.replay import Replay
from app.study.store import open_session
from app.world.body import Creature, load_body_spec
from app.world.scene import World

#: Playback speeds the panel offers (and [ / ] step through).
SPEEDS = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0)
#: Ticks the replay process sends per message: few wake-ups on both sides, under 0.2 s of lag.
BATCH_TICKS = 10
#: Keep at most this many ticks' snapshots (~5 kB each, ~200 MB: an hour at 50 Hz); longer
#: sessions keep every n-th tick, so seeking lands on the nearest one kept.
MAX_KEPT_TICKS = 36_000
#: Ticks of history handed to the overlay after a jump (its plots show the last 10 s anyway).
HISTORY_TICKS = 500
#: Longest wait for the replay process's first tick (imports, building the world).
START_TIMEOUT_S = 60.0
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


class PlaybackSim:
    """The sim interface of a window that shows snapshots it does not simulate: the creature of
    a world built like the session's (never stepped), no input, no tuning."""

    inline = True
    tunable = False
    device = None
    input_status = "replay"

    def __init__(self, replay: Replay, snapshot: Snapshot) -> None:
        setup = replay.setup
        self.replay = replay
        self.config: Config = setup.config
        self.mouse = MouseDriver(setup.config.pointer.start)  # moved by the window, drives nothing
        self._physics = Physics(setup.config.physics.dt, setup.config.physics.solver_iterations)
        self._world = World(self._physics, setup.config, load_body_spec(), setup.objects)
        self.snapshot = snapshot
        self.paused = False

    @property
    def creature(self) -> Creature:
        """The creature (for the renderer)."""
        return self._world.creature

    def advance(self, dt: float) -> int:
        """Nothing moves by itself."""
        return 0

    def step(self) -> None:
        """Nothing to step."""

    def set_paused(self, paused: bool) -> None:
        """Remember it."""
        self.paused = paused

    def reconfigure(self, changes: Mapping[str, Any], source: str) -> None:
        """A recording is not retuned."""

    def send_pointer(self) -> None:
        """No hand to move."""

    def grab(self, name: str | None = None) -> None:
        """No hand to grasp with."""

    def pick(self, origin: Any, direction: Any, slack: float = 0.0) -> None:
        """A recording's apples are not for taking: nothing is picked."""
        return None

    def release(self) -> None:
        """No hand to let go."""

    def drain(self) -> list[Snapshot]:
        """No new snapshots of its own."""
        return []

    def close(self) -> None:
        """Release this side's world."""
        self._physics.close()


def _simulate(conn: Any, session: str) -> None:
    """The replay process: re-simulate, sending (ticks, packed snapshots, configs) in batches."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    replay = Replay.open(session)
    stride = max(1, -(-replay.ticks // MAX_KEPT_TICKS))
    batch: list[tuple[int, bytes]] = []
    config = replay.setup.config
    try:
        for k, runtime, snapshot in replay.run(start=True):
            if runtime.config is not config:
                config = runtime.config
                conn.send(("config", k, config.to_dict()))  # a Config holds read-only mappings: sent plain
            if k % stride == 0 or k == replay.ticks:
                batch.append((k, pack(snapshot)))
            if len(batch) >= BATCH_TICKS or k == replay.ticks:
                conn.send(("ticks", batch))
                batch = []
            if conn.poll():
                return  # the window asked to quit (or went away)
        conn.send(("done", replay.ticks))
        conn.recv()  # wait to be told to quit
    except (EOFError, BrokenPipeError, ConnectionResetError):
        return


class ReplaySim(PlaybackSim):
    """A recorded session played in a window: a play head over the replay process's ticks."""

    tunable = False

    def __init__(self, session: str | Path) -> None:
        replay = Replay.open(session)
        context = multiprocessing.get_context("spawn")  # never fork a process holding a GL context
        self.conn, child = context.Pipe()
        self.proc = context.Process(target=_simulate, args=(child, str(session)), name="vcreature-replay",
                                    daemon=True)
        self.proc.start()
        child.close()
        self.frames: dict[int, bytes] = {}
        self.kept: list[int] = []        # tick numbers received, in order
        self.configs: list[tuple[int, Config]] = [(0, replay.setup.config)]
        self.done = False
        self.path = Path(session)
        while 0 not in self.frames:
            if self.done or not self.conn.poll(START_TIMEOUT_S):
                self.close_process()
                raise RuntimeError("the replay process did not start")
            self.receive()
        super().__init__(replay, unpack(self.frames[0]))
        self.dt = replay.setup.config.physics.control_dt
        self.ticks = replay.ticks
        self.duration = replay.ticks * self.dt
        self.events = session_events(self.path)
        self.head = 0.0                  # simulated seconds shown
        self.speed = 1.0
        self._shown = -1
        self._history_from = 0

    @property
    def simulated(self) -> float:
        """Simulated seconds available so far."""
        return self.kept[-1] * self.dt

    @property
    def available_share(self) -> float:
        """Share of the session re-simulated so far."""
        return 1.0 if self.ticks == 0 else self.kept[-1] / self.ticks

    def receive(self) -> None:
        """Take what the replay process sent."""
        try:
            while self.conn.poll():
                message = self.conn.recv()
                if message[0] == "ticks":
                    for k, data in message[1]:
                        self.frames[k] = data
                        self.kept.append(k)
                elif message[0] == "config":
                    self.configs.append((message[1], config_from_dict(message[2], f"{self.path} replay")))
                elif message[0] == "done":
                    self.done = True
        except (EOFError, ConnectionResetError, OSError):
            self.done = True

    def advance(self, dt: float) -> int:
        """Move the play head by `dt` x speed (not while paused, not past what is simulated)."""
        self.receive()
        if not self.paused:
            self.head = min(self.head + dt * self.speed, self.simulated)
            if self.head >= self.duration - 1e-9 and self.done:
                self.paused = True  # the end: stay on the last frame
        return self._show()

    def _show(self) -> int:
        """Make `snapshot` the kept tick at the play head; returns the ticks moved."""
        tick = self.tick_at(self.head)
        if tick == self._shown:
            return 0
        moved = abs(tick - self._shown)
        if tick < self._shown or tick - self._shown > HISTORY_TICKS:
            self._history_from = max(tick - HISTORY_TICKS, 0)
        else:
            self._history_from = self._shown + 1
        self._shown = tick
        self.snapshot = unpack(self.frames[tick])
        self.config = self.config_at(tick)
        return moved

    def tick_at(self, t: float) -> int:
        """The last kept tick at or before `t`."""
        import bisect

        want = int(round(min(max(t, 0.0), self.simulated) / self.dt))
        i = bisect.bisect_right(self.kept, want) - 1
        return self.kept[max(i, 0)]

    def config_at(self, tick: int) -> Config:
        """The config in effect after `tick` (the recorded changes applied)."""
        current = self.configs[0][1]
        for k, config in self.configs:
            if k > tick:
                break
            current = config
        return current

    def seek(self, t: float) -> None:
        """Put the play head at `t` (clamped to the session and to what is simulated)."""
        self.head = min(max(t, 0.0), self.duration)
        self.head = min(self.head, self.simulated)
        self._show()

    def set_speed(self, speed: float) -> None:
        """Playback speed (a multiple of real time)."""
        self.speed = float(speed)

    def faster(self, steps: int) -> None:
        """The next speed up (steps > 0) or down in SPEEDS."""
        here = min(range(len(SPEEDS)), key=lambda i: abs(SPEEDS[i] - self.speed))
        self.speed = SPEEDS[min(max(here + steps, 0), len(SPEEDS) - 1)]

    def step(self) -> None:
        """One control tick forward (while paused)."""
        self.receive()
        self.seek(self.head + self.dt)

    def set_paused(self, paused: bool) -> None:
        """Pause or play (playing from the end starts over)."""
        if not paused and self.head >= self.duration - 1e-9:
            self.seek(0.0)
        self.paused = paused

    def drain(self) -> list[Snapshot]:
        """The ticks passed since the last drain (after a jump, the last HISTORY_TICKS), for the
        overlay's history."""
        start, end = self._history_from, self._shown
        self._history_from = end + 1
        if end < start:
            return []
        import bisect

        lo, hi = bisect.bisect_left(self.kept, start), bisect.bisect_right(self.kept, end)
        return [unpack(self.frames[k]) for k in self.kept[lo:hi]]

    def close(self) -> None:
        """Stop the replay process and release this side's world."""
        self.close_process()
        super().close()

    def close_process(self) -> None:
        """Stop the replay process."""
        from app.window.sim import stop_child

        stop_child(self.conn, self.proc)


def manifest_title(replay: Replay) -> str:
    """A one-line description of the session for the window title and the panel."""
    m = replay.manifest
    return f"{m.get('session_id', replay.path.name)}: participant {m.get('participant')}, protocol " \
           f"{(m.get('protocol') or {}).get('name')}, {json.dumps(m.get('device'))[1:-1]}"
