"""The experimenter's panel of a windowed study: who, which protocol, how far, and the controls.

Shows the participant code, the protocol, the session folder, elapsed time against the
duration, the schedule step in effect and when the next one comes; offers pause/resume, stop
(asked twice, so a slip of the hand does not end a session) and a marker with a free-text
note (Enter in the note field marks too).  It draws inside the overlay's frame and acts only
through the callables it is given; F2 hides it, so the participant's view stays clean.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

from imgui_bundle import imgui

from app.study.live import COMPLETE, PAUSED, STOPPED, StudyStatus
from app.ui.study_words import schedule_words

STATE_COLOURS = {"running": (0.35, 0.85, 0.45, 1.0), PAUSED: (1.0, 0.80, 0.30, 1.0),
                 COMPLETE: (0.55, 0.75, 1.0, 1.0), STOPPED: (1.0, 0.45, 0.40, 1.0)}
STATE_WORDS = {"running": "RECORDING", PAUSED: "PAUSED (recording kept)", COMPLETE: "COMPLETE, saved",
               STOPPED: "STOPPED, saved"}
PANEL_WIDTH = 360.0


class StudyControls(Protocol):
    """What the panel reads and asks of the session (the sim's `study`)."""

    def status(self) -> StudyStatus | None:
        """The session now."""
        ...

    def mark(self, text: str) -> None:
        """Log a marker."""
        ...

    def stop(self) -> None:
        """End the session early."""
        ...


def clock(seconds: float, tenths: bool = False) -> str:
    """mm:ss (mm:ss.s with `tenths`)."""
    seconds = max(seconds, 0.0)
    text = f"{int(seconds // 60):02d}:{int(seconds % 60):02d}"
    return f"{text}.{int(seconds * 10) % 10}" if tenths else text


class StudyPanel:
    """The panel's state between frames (the note being typed, a stop awaiting confirmation)."""

    def __init__(self, study: StudyControls, set_paused: Callable[[bool], None]) -> None:
        self.study = study
        self.set_paused = set_paused
        self.note = ""
        self.confirm_stop = False
        self.last_mark = ""

    def draw(self, size: tuple[int, int]) -> None:
        """Lay the panel out at the right edge, above the status line (inside an ImGui frame)."""
        status = self.study.status()
        width = min(PANEL_WIDTH, 0.34 * size[0])
        imgui.set_next_window_pos(imgui.ImVec2(size[0] - width - 10.0, size[1] - 44.0), imgui.Cond_.always,
                                  imgui.ImVec2(0.0, 1.0))
        imgui.set_next_window_size(imgui.ImVec2(width, 0.0), imgui.Cond_.always)
        flags = imgui.WindowFlags_.no_resize | imgui.WindowFlags_.no_move | imgui.WindowFlags_.no_collapse
        imgui.begin("Study session", None, flags)
        if status is None:
            imgui.text("starting the session...")
            imgui.end()
            return
        imgui.text(f"Participant {status.participant}    protocol {status.protocol}")
        imgui.text_colored(imgui.ImVec4(*STATE_COLOURS.get(status.state, (1, 1, 1, 1))),
                           STATE_WORDS.get(status.state, status.state))
        share = min(status.elapsed / status.duration, 1.0) if status.duration > 0 else 0.0
        imgui.progress_bar(share, imgui.ImVec2(-1, 0), f"{clock(status.elapsed)} / {clock(status.duration)}")
        imgui.text_wrapped(schedule_words(status.steps, status.fired, status.elapsed))
        if not status.finished:
            self._controls(status)
        imgui.text_disabled(f"markers {status.markers}   ticks {status.ticks}")
        imgui.push_text_wrap_pos(width - 10)
        imgui.text_disabled(status.path)
        imgui.text_disabled(f"last marker: {self.last_mark or '-'}")  # always a line: the buttons stay put
        if status.finished:
            imgui.text("The session is closed. Esc closes the window.")
        imgui.pop_text_wrap_pos()
        imgui.end()

    def _controls(self, status: StudyStatus) -> None:
        paused = status.state == PAUSED
        if imgui.button("Resume" if paused else "Pause"):
            self.set_paused(not paused)
        imgui.same_line()
        if not self.confirm_stop:
            if imgui.button("Stop"):
                self.confirm_stop = True
        else:
            if imgui.button("Confirm stop"):
                self.study.stop()
                self.confirm_stop = False
            imgui.same_line()
            if imgui.button("Cancel"):
                self.confirm_stop = False
        imgui.push_item_width(-60)
        entered, self.note = imgui.input_text_with_hint("##note", "note for the marker", self.note,
                                                        imgui.InputTextFlags_.enter_returns_true)
        imgui.pop_item_width()
        imgui.same_line()
        if imgui.button("Mark") or entered:
            self.mark()

    def mark(self) -> None:
        """Log a marker with the note typed so far, then clear the note."""
        text = self.note.strip()
        self.study.mark(text)
        self.last_mark = text or "(no note)"
        self.note = ""
