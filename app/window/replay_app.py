"""`vcreature replay SESSION --window`: the exhibit window playing a recorded session.

The window is the exhibit's own (`ExhibitApp`: the same renderer, overlay, cameras and aids),
its sim a `ReplayingSim` (`app.host.remote_replay.ReplaySim`) and its extra panel the
`ReplayPanel`.  Keys beyond the exhibit's: Space play/pause, Left/Right 5 s back/forward (in
the exhibit view; the orbit view keeps the arrows for the camera), Home/End, [ and ] slower/
faster, period one tick forward while paused.
"""

from __future__ import annotations

import glfw

from app.host.protocol import ReplayingSim
from app.host.remote_replay import ReplaySim
from app.ui.replay_panel import JUMP_S, ReplayPanel
from app.window.app import ExhibitApp, Options, run_in_window


class ReplayApp(ExhibitApp):
    """The exhibit window over a replayed session."""

    sim: ReplayingSim

    def __init__(self, sim: ReplayingSim, window: object, options: Options | None = None) -> None:
        super().__init__(sim, window, options)  # type: ignore[arg-type]
        self.panels.append(ReplayPanel(sim, sim.title))

    def set_paused(self, paused: bool) -> None:
        """Play or pause the replay."""
        self.sim.set_paused(paused)
        self.paused = self.sim.paused

    def bind_keys(self) -> None:
        """The exhibit's keys, and the replay's over them."""
        super().bind_keys()
        keys, sim = self.keys, self.sim
        exhibit_view = lambda: not self.orbit_view  # noqa: E731 - the arrows turn the orbit camera there
        keys.bind(glfw.KEY_SPACE, lambda: self.set_paused(not sim.paused), "play or pause")
        keys.bind(glfw.KEY_PERIOD, sim.step, "one tick forward", repeat=True, when=lambda: sim.paused)
        keys.bind(glfw.KEY_LEFT, lambda: sim.seek(sim.head - JUMP_S), "5 s back", repeat=True, when=exhibit_view)
        keys.bind(glfw.KEY_RIGHT, lambda: sim.seek(sim.head + JUMP_S), "5 s on", repeat=True, when=exhibit_view)
        keys.bind(glfw.KEY_HOME, lambda: sim.seek(0.0), "to the start")
        keys.bind(glfw.KEY_END, lambda: sim.seek(sim.duration), "to the end")
        keys.bind(glfw.KEY_LEFT_BRACKET, lambda: sim.faster(-1), "slower")
        keys.bind(glfw.KEY_RIGHT_BRACKET, lambda: sim.faster(1), "faster")

    def draw_front(self, snapshot: object, dt: float) -> None:
        """Draw as the exhibit does, the status line saying whether the replay plays."""
        self.paused = self.sim.paused
        super().draw_front(snapshot, dt)  # type: ignore[arg-type]


def run_replay_window(session: str, size: tuple[int, int] = (1280, 720), fullscreen: bool = False,
                      backend: str = "glfw", operator: bool = False, max_seconds: float | None = None,
                      speed: float = 1.0) -> int:
    """Open the replay window on `session` and play it from the start; returns the exit code."""
    from app.window.backends import open_window

    sim = ReplaySim(session)
    sim.set_speed(speed)
    return run_in_window(sim, lambda: open_window(backend, size, fullscreen, f"vcreature replay {sim.path.name}"),
                         lambda window: ReplayApp(sim, window, Options(operator=operator, max_seconds=max_seconds,
                                                                       hint=False, layout="replay")))
