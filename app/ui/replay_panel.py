"""The replay's controls: where in the session, play/pause, speed, and its landmarks to jump to.

A time slider over the whole session (the experimenter's markers as ticks on it, the part
not re-simulated yet shown as a share), the transport buttons, the speeds of `SPEEDS`, and
the session's markers, schedule steps and grasps as a list: a click puts the play head there.
It draws inside the overlay's frame and acts only on the replaying sim it is given.
"""

from __future__ import annotations

from imgui_bundle import imgui

from app.host.protocol import ReplayingSim
from app.study.player import SPEEDS
from app.ui.study_panel import clock

#: Seconds the -5 s / +5 s buttons (and the Left / Right keys) move the play head.
JUMP_S = 5.0
#: Room the overlay's attention and history panels take at the left edge (their width and margins).
LEFT_PANELS_W = 460.0
#: The markers' ticks on the time slider (the report draws markers in the same orange).
MARKER_COLOUR = (1.0, 0.50, 0.05, 1.0)
#: The panel's events list: at most this many rows tall.
EVENT_ROWS = 7


class ReplayPanel:
    """Transport controls and the jump list of one replayed session."""

    def __init__(self, sim: ReplayingSim, title: str) -> None:
        self.sim = sim
        self.title = title

    def draw(self, size: tuple[int, int]) -> None:
        """Lay the panel out at the bottom right, above the status line and clear of the overlay's
        history panel on the left (inside an ImGui frame)."""
        sim = self.sim
        width = max(min(720.0, size[0] - LEFT_PANELS_W), min(size[0] - 20.0, 420.0))
        imgui.set_next_window_pos(imgui.ImVec2(size[0] - 10.0, size[1] - 44.0), imgui.Cond_.always,
                                  imgui.ImVec2(1.0, 1.0))
        imgui.set_next_window_size(imgui.ImVec2(width, 0.0), imgui.Cond_.always)
        flags = imgui.WindowFlags_.no_resize | imgui.WindowFlags_.no_move | imgui.WindowFlags_.no_collapse
        imgui.begin("Replay", None, flags)
        imgui.text_wrapped(self.title)
        imgui.push_item_width(-1)
        changed, head = imgui.slider_float("##time", sim.head, 0.0, max(sim.duration, 1e-3),
                                           f"{clock(sim.head, tenths=True)} / {clock(sim.duration)}")
        imgui.pop_item_width()
        self._marks_on_slider()
        if changed:
            sim.seek(head)
        if sim.available_share < 1.0:
            imgui.progress_bar(sim.available_share, imgui.ImVec2(-1, 4), "")
            imgui.text_disabled(f"re-simulating: {sim.available_share:.0%} ready")
        if imgui.button("|<"):
            sim.seek(0.0)
        imgui.same_line()
        if imgui.button(f"-{JUMP_S:.0f} s"):
            sim.seek(sim.head - JUMP_S)
        imgui.same_line()
        if imgui.button("Play" if sim.paused else "Pause", imgui.ImVec2(60, 0)):
            sim.set_paused(not sim.paused)
        imgui.same_line()
        if imgui.button(f"+{JUMP_S:.0f} s"):
            sim.seek(sim.head + JUMP_S)
        imgui.same_line()
        if imgui.button(">|"):
            sim.seek(sim.duration)
        imgui.same_line(0, 18)
        imgui.text("speed")
        for speed in SPEEDS:
            imgui.same_line()
            if imgui.radio_button(f"{speed:g}x", abs(sim.speed - speed) < 1e-9):
                sim.set_speed(speed)
        if sim.events:
            rows = min(len(sim.events), EVENT_ROWS)
            imgui.begin_child("##events", imgui.ImVec2(-1, rows * imgui.get_text_line_height_with_spacing() + 8))
            for i, event in enumerate(sim.events):
                label = f"{clock(event.t, tenths=True)}  {event.kind:<9} {event.text}"
                if imgui.selectable(f"{label}##ev{i}", False)[0]:
                    sim.seek(event.t)
            imgui.end_child()
        imgui.end()

    def _marks_on_slider(self) -> None:
        """The experimenter's markers as orange ticks along the time slider just drawn."""
        sim = self.sim
        lo, hi = imgui.get_item_rect_min(), imgui.get_item_rect_max()
        draw = imgui.get_window_draw_list()
        colour = imgui.color_convert_float4_to_u32(imgui.ImVec4(*MARKER_COLOUR))
        for event in sim.events:
            if event.kind == "marker" and sim.duration > 0:
                x = lo.x + (hi.x - lo.x) * min(max(event.t / sim.duration, 0.0), 1.0)
                draw.add_line(imgui.ImVec2(x, lo.y), imgui.ImVec2(x, lo.y + 5), colour, 2.0)
                draw.add_line(imgui.ImVec2(x, hi.y - 5), imgui.ImVec2(x, hi.y), colour, 2.0)
