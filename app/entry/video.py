"""`render-video`: a session re-simulated headless and drawn offline through EGL to MP4.

Frames are taken at `fps` from `--from` to `--to` (simulated seconds), each the state of the
control tick nearest the frame's time, drawn by the exhibit window's own code (`ExhibitApp`
on an offscreen window, from the fixed exhibit camera), so a video shows the frames the live
window shows; they are piped as raw RGB to the ffmpeg binary that the imageio-ffmpeg wheel
ships (H.264, yuv420p).  `overlay` adds what the operator's view adds (the overlay's panels
and the visual aids) and a thin time bar along the bottom edge.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

from app.entry.terminal import Progress
from app.study.replay import Replay
from app.study.store import SessionError

FFMPEG_HINT = "render-video needs the imageio-ffmpeg package (pip install imageio-ffmpeg), which ships ffmpeg"


class VideoError(Exception):
    """A video that cannot be made as asked (bad range or size, output exists, no encoder)."""


def time_bar(image: np.ndarray, share: float) -> np.ndarray:
    """A 2-pixel bar along the bottom edge, filled to `share` of the width."""
    out = image.copy()
    h, w = out.shape[:2]
    rows = slice(max(h - 2, 0), h)
    out[rows, :] = (40, 40, 40)
    out[rows, : int(round(w * min(max(share, 0.0), 1.0)))] = (255, 200, 40)
    return out


def frame_ticks(start: float, end: float, fps: float, dt: float, last_tick: int) -> list[int]:
    """The control tick drawn in each frame: frames at start + i/fps for i < (end - start)·fps."""
    count = int(round((end - start) * fps))
    return [min(int(round((start + i / fps) / dt)), last_tick) for i in range(count)]


def render_video(session: str | Path, out: Path, start: float = 0.0, end: float | None = None,
                 size: tuple[int, int] = (640, 360), fps: float = 30.0, overlay: bool = False,
                 force: bool = False, progress: bool = True) -> tuple[Path, int]:
    """Re-simulate and write the MP4; returns (path, frames written)."""
    replay = Replay.open(session)
    dt = replay.setup.config.physics.control_dt
    length = replay.ticks * dt
    end = length if end is None else end
    if out.suffix.lower() != ".mp4":
        raise VideoError(f"{out}: give an .mp4 file to write")
    if out.is_dir():
        raise VideoError(f"{out}: is a directory; give the .mp4 file to write")
    if not out.parent.exists():
        raise VideoError(f"{out}: its folder {out.parent} does not exist")
    if out.exists() and not force:
        raise VideoError(f"{out}: already exists; use --force to overwrite")
    if not (0.0 <= start < end <= length + 1e-9):
        raise VideoError(f"--from {start} --to {end}: need 0 <= from < to <= {length:.2f} s (the session's length)")
    if not (0.0 < fps <= 240.0):
        raise VideoError(f"--fps {fps}: expected more than 0 and at most 240")
    if size[0] % 2 or size[1] % 2:
        raise VideoError(f"--size {size[0]}x{size[1]}: H.264 needs an even width and height")
    try:
        import imageio_ffmpeg
    except ImportError:
        raise VideoError(FFMPEG_HINT) from None
    from app.host.local import PlaybackSim
    from app.study.recording import ReplayDriver
    from app.study.session import build_runtime
    from app.window.app import ExhibitApp, Options
    from app.window.backends import NullWindow

    ticks = frame_ticks(start, end, fps, dt, replay.ticks)
    if not ticks:
        raise VideoError(f"--from {start} --to {end} at {fps} fps gives no frames")
    runtime = build_runtime(replay.setup, ReplayDriver(replay.inputs))
    bar = Progress(len(ticks), f"render {out.name}", sys.stderr if progress else _Silent())
    writer: Any = None
    written = 0
    partial = out.with_name(f".{out.stem}.partial{out.suffix}")  # renamed to `out` only when complete
    try:
        # The live window's own drawing code on an offscreen window: the same frames it shows.
        sim = PlaybackSim(replay.setup.config, replay.setup.objects, runtime.snapshot)
        window = NullWindow(size)
        try:
            app = ExhibitApp(sim, window, Options(operator=overlay, render_scale=1.0, hint=False))  # type: ignore[arg-type]
        except BaseException:
            window.close()
            sim.close()
            raise
        try:
            writer = imageio_ffmpeg.write_frames(str(partial), size, fps=fps, codec="libx264", pix_fmt_out="yuv420p",
                                                 macro_block_size=2, quality=7, ffmpeg_log_level="error")
            writer.send(None)
            tick, snapshot = 0, runtime.snapshot
            for i, want in enumerate(ticks):
                moved = 0
                while tick < want:
                    snapshot = runtime.tick()
                    tick += 1
                    moved += 1
                    if overlay:
                        app.overlay.history.record(snapshot)
                sim.snapshot, sim.config = snapshot, runtime.config
                app.meter.add(snapshot.state.t, moved * dt, moved)  # the status line's rates, in video time
                app.draw(1.0 / fps)
                image = window.read_pixels()
                if overlay:
                    image = time_bar(image, (snapshot.state.t - start) / max(end - start, 1e-9))
                writer.send(np.ascontiguousarray(image))
                window.end_frame()
                written += 1
                bar.update(i + 1)
            writer.close()
            writer = None
            os.replace(partial, out)
        finally:
            app.close()
            sim.close()
    except BaseException:
        if writer is not None:
            writer.close()
        partial.unlink(missing_ok=True)  # an existing video (with --force) is left as it was
        raise
    finally:
        runtime.close()
        bar.close()
    return out, written


class _Silent:
    """A stream that is not a terminal (no progress bar)."""

    def isatty(self) -> bool:
        """Never a terminal."""
        return False


def count_frames(path: Path) -> tuple[int, tuple[int, int]]:
    """(frames, (width, height)) of a video, decoded with imageio-ffmpeg (for tests)."""
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(path))
    meta = reader.__next__()
    n = sum(1 for _ in reader)
    return n, tuple(meta["size"])  # type: ignore[return-value]


__all__ = ["SessionError", "VideoError", "count_frames", "frame_ticks", "render_video"]
