"""Markers and the focus as Lab Streaming Layer streams, for synchronising a session with eye
trackers, EEG and other lab recorders (LabRecorder stores them next to their streams).

`LslStreams` opens two string outlets named after the session: `vcreature-markers` (type
Markers: the experimenter's markers, schedule steps, pause/resume, start and end, each as
`kind: text`) and `vcreature-focus` (type Focus: the name of what the creature attends to,
at every change).  Samples are stamped with LSL's clock when they are pushed, which is when
the tick that made them was logged.  `NoStreams` is the variant for sessions without LSL.
pylsl is optional: only `--lsl` needs it.
"""

from __future__ import annotations

from typing import Any

#: Event kinds sent on the markers stream (everything else stays in the database only).
MARKER_KINDS = ("marker", "schedule", "pause", "resume", "start", "end")
LSL_HINT = "--lsl needs the pylsl package (pip install pylsl), which ships liblsl"


class StreamsUnavailable(Exception):
    """LSL was asked for but cannot be used here."""


class NoStreams:
    """No LSL: events stay in the session database."""

    def push(self, kind: str, subject: str | None) -> None:
        """Nothing to send."""

    def close(self) -> None:
        """Nothing to close."""


class LslStreams:
    """The session's two LSL outlets."""

    def __init__(self, session_id: str) -> None:
        try:
            import pylsl
        except ImportError:
            raise StreamsUnavailable(LSL_HINT) from None
        self._pylsl = pylsl
        self.markers: Any = pylsl.StreamOutlet(pylsl.StreamInfo(
            "vcreature-markers", "Markers", 1, pylsl.IRREGULAR_RATE, "string", f"{session_id}-markers"))
        self.focus: Any = pylsl.StreamOutlet(pylsl.StreamInfo(
            "vcreature-focus", "Focus", 1, pylsl.IRREGULAR_RATE, "string", f"{session_id}-focus"))

    def push(self, kind: str, subject: str | None) -> None:
        """Send one session event where a stream carries its kind."""
        if kind == "focus":
            self.focus.push_sample([subject or ""])
        elif kind in MARKER_KINDS:
            self.markers.push_sample([f"{kind}: {subject}" if subject else kind])

    def close(self) -> None:
        """Close both outlets (inlets see the streams end)."""
        self.markers = self.focus = None


def check_lsl() -> None:
    """StreamsUnavailable with the install hint when pylsl cannot be imported."""
    try:
        import pylsl  # noqa: F401
    except ImportError:
        raise StreamsUnavailable(LSL_HINT) from None
