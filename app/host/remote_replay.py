"""A recorded session played in a window: a play head over the ticks a replay process re-simulates.

The child (`modes.ReplayMode`) re-simulates the session from its manifest and logged inputs
as fast as it runs and sends every tick's snapshot (pickled and zlib-compressed, ~5 kB) in
batches; `ReplaySim` keeps them all, so playing, pausing, changing speed and seeking backwards
are instant, and seeking forwards waits only for ticks not simulated yet (a replay runs 2-3x
faster than real time, so it stays ahead of playback at 1x and 2x).  It draws like a
`PlaybackSim` (a world built like the session's, never stepped).
"""

from __future__ import annotations

import bisect
from pathlib import Path

from app.config import Config, config_from_dict
from app.host.child import START_TIMEOUT_S, Child, ChildGone
from app.host.local import PlaybackSim
from app.host.messages import FromChild, ReplayConfig, ReplayDone, ReplayTicks
from app.host.modes import ReplayMode
from app.host.serve import serve
from app.runtime import Snapshot
from app.study.player import SPEEDS, manifest_title, session_events, unpack
from app.study.replay import Replay

#: Ticks of history handed to the overlay after a jump (its plots show the last 10 s anyway).
HISTORY_TICKS = 500


class ReplaySim(PlaybackSim):
    """A recorded session played in a window (see the module docstring)."""

    def __init__(self, session: str | Path) -> None:
        replay = Replay.open(session)
        self.replay = replay
        self.path = Path(session)
        self.frames: dict[int, bytes] = {}
        self.kept: list[int] = []        # tick numbers received, in order
        self.configs: list[tuple[int, Config]] = [(0, replay.setup.config)]
        self.done = False
        self.child = Child(serve, (ReplayMode, str(session)), "replay")
        self.take(self.child.first())
        while 0 not in self.frames:
            if self.done or not self.child.wait(START_TIMEOUT_S):
                self.child.stop()
                raise RuntimeError("the replay process did not start")
            self.receive()
        super().__init__(replay.setup.config, replay.setup.objects, unpack(self.frames[0]))
        self.dt = replay.setup.config.physics.control_dt
        self.ticks = replay.ticks
        self.duration = replay.ticks * self.dt
        self.events = session_events(self.path)
        self.head = 0.0                  # simulated seconds shown
        self.speed = 1.0
        self._shown = -1
        self._history_from = 0

    @property
    def title(self) -> str:
        """One line naming the session."""
        return manifest_title(self.replay)

    @property
    def simulated(self) -> float:
        """Simulated seconds available so far."""
        return self.kept[-1] * self.dt

    @property
    def available_share(self) -> float:
        """Share of the session re-simulated so far."""
        return 1.0 if self.ticks == 0 else self.kept[-1] / self.ticks

    def take(self, message: FromChild) -> None:
        """Keep one message of the replay process."""
        if isinstance(message, ReplayTicks):
            for k, data in message.batch:
                self.frames[k] = data
                self.kept.append(k)
        elif isinstance(message, ReplayConfig):
            self.configs.append((message.tick, config_from_dict(message.config, f"{self.path} replay")))
        elif isinstance(message, ReplayDone):
            self.done = True

    def receive(self) -> None:
        """Take what the replay process sent (a process that went away has sent all it will)."""
        try:
            for message in self.child.received():
                self.take(message)
        except ChildGone:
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
        lo, hi = bisect.bisect_left(self.kept, start), bisect.bisect_right(self.kept, end)
        return [unpack(self.frames[k]) for k in self.kept[lo:hi]]

    def close(self) -> None:
        """Stop the replay process and release this side's world."""
        self.child.stop()
        super().close()
