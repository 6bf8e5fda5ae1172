"""What every command shares at the terminal: a progress bar, the --size option, OS errors in one line."""

from __future__ import annotations

import sys
from typing import IO

from app.settings import SettingsError


class Progress:
    """A one-line progress bar on a terminal; silent when the stream is not one (a pipe, a log)."""

    def __init__(self, total: float, label: str, stream: IO[str] | None = None) -> None:
        stream = stream if stream is not None else sys.stderr  # the stderr of now, not of the import
        self.total, self.label, self.stream = max(total, 1e-9), label, stream
        self.enabled = bool(getattr(stream, "isatty", lambda: False)())
        self.shown = -1

    def update(self, done: float) -> None:
        """Redraw when the percentage changes."""
        percent = int(100 * done / self.total)
        if self.enabled and percent != self.shown:
            self.shown = percent
            self.stream.write(f"\r{self.label} [{'#' * (percent // 4):<25}] {percent:3d}%")
            self.stream.flush()

    def close(self) -> None:
        """End the line."""
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()


def parse_size(text: str) -> tuple[int, int]:
    """'1280x720' to (1280, 720); anything else is a SettingsError naming the flag."""
    try:
        if not text.isascii():
            raise ValueError(text)
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise SettingsError("--size", "", f"{text!r} is not WIDTHxHEIGHT, e.g. 1280x720") from None
    if not (16 <= width <= 8192 and 16 <= height <= 8192):
        raise SettingsError("--size", "", f"{text!r}: width and height must be 16 to 8192 pixels")
    return width, height


def os_error_line(error: OSError) -> str:
    """An operating-system error as one line naming the file: `PATH: what went wrong`."""
    where = error.filename if error.filename is not None else "a file"
    also = f" -> {error.filename2}" if getattr(error, "filename2", None) else ""
    return f"{where}{also}: {error.strerror or error}"
