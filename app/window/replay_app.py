"""`vcreature replay SESSION --window`: the exhibit window playing a recorded session.

The window is the exhibit's own (`ExhibitApp`: the same renderer, overlay, cameras and aids),
its sim a `ReplaySim` and its extra panel the `ReplayPanel`.  Keys beyond the exhibit's:
Space play/pause, Left/Right 5 s back/forward (in the exhibit view; the orbit view keeps the
arrows for the camera), Home/End, [ and ] slower/faster, period one tick forward while paused.
"""

from __future__ import annotations

import glfw

from app.study.player import ReplaySim, manifest_title
from app.ui.replay_panel import JUMP_S, ReplayPanel
from app.window.app import ExhibitApp, Options, run_in_window
from app.window.backends import Event


class ReplayApp(ExhibitApp):
    """The exhibit window over a replayed session."""

    sim: ReplaySim

    def __init__(self, sim: ReplaySim, window: object, options: Options | None = None) -> None:
        super().__init__(sim, window, options)  # type: ignore[arg-type]
        self.panels.append(ReplayPanel(sim, manifest_title(sim.replay)))

    def set_paused(self, paused: bool) -> None:
        """Play or pause the replay."""
        self.sim.set_paused(paused)
        self.paused = self.sim.paused

    def _key(self, event: Event) -> None:
        """The replay's keys, then the exhibit's."""
        key, press = event.key, event.action == glfw.PRESS
        sim = self.sim
        if key == glfw.KEY_SPACE and press:
            self.set_paused(not sim.paused)
        elif key == glfw.KEY_PERIOD and sim.paused:
            sim.step()
        elif key in (glfw.KEY_LEFT, glfw.KEY_RIGHT) and not self.orbit_view:
            sim.seek(sim.head + (JUMP_S if key == glfw.KEY_RIGHT else -JUMP_S))
        elif key == glfw.KEY_HOME and press:
            sim.seek(0.0)
        elif key == glfw.KEY_END and press:
            sim.seek(sim.duration)
        elif key in (glfw.KEY_LEFT_BRACKET, glfw.KEY_RIGHT_BRACKET) and press:
            sim.faster(1 if key == glfw.KEY_RIGHT_BRACKET else -1)
        else:
            super()._key(event)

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
