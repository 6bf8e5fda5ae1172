"""The soak test behind `make soak`: hours of simulated exhibit life with random visitors.

`python -m app.kiosk.soak --hours 1` runs the headless kiosk loop as fast as the machine
allows (about 2.5x real time on one core) with counters and logs in a temporary folder, prints
the figures and exits 1 when a check fails: a non-finite state reaching a frame, an idle
reset that did not restore the start-up scene, or resident memory growing 5% or more after
warm-up.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from dataclasses import asdict, replace
from pathlib import Path

from app.config import load_config
from app.kiosk.controller import FrameResult, KioskController
from app.kiosk.counters import Counters
from app.kiosk.headless import SoakReport, resident_bytes, soak
from app.kiosk.kiosk_config import load_kiosk_config
from app.kiosk.logs import close_logging, setup_logging
from app.kiosk.visitor import RandomVisitor
from app.settings import SettingsError

MAX_RSS_GROWTH = 0.05


class SoakStatus:
    """Prints one line every `every` simulated seconds, so a long soak shows it is alive."""

    def __init__(self, total: float, every: float = 300.0) -> None:
        self.total, self.every, self.next = total, every, every
        self.start = time.perf_counter()

    def __call__(self, controller: KioskController, result: FrameResult) -> None:
        """Called after every frame."""
        if controller.now >= self.next:
            self.next += self.every
            stats = controller.stats
            print(f"soak: {controller.now / 60:5.0f} of {self.total / 60:.0f} min simulated "
                  f"({time.perf_counter() - self.start:.0f} s wall), {stats.idle_resets} idle resets, "
                  f"{stats.rebuilds} rebuilds, {resident_bytes() / 2**20:.1f} MiB", flush=True)


def failures(report: SoakReport, warmup: float) -> list[str]:
    """The soak checks that failed (empty when all passed)."""
    found = []
    if report.non_finite_frames:
        found.append(f"{report.non_finite_frames} frames showed a non-finite state")
    if report.failed_restores:
        found.append(f"{len(report.failed_restores)} resets did not restore the scene: {report.failed_restores[:3]}")
    growth = report.rss_growth(warmup)
    if growth >= MAX_RSS_GROWTH:
        found.append(f"resident memory grew {100 * growth:.1f}% after warm-up (limit {100 * MAX_RSS_GROWTH:.0f}%)")
    return found


def main(argv: list[str] | None = None) -> int:
    """Run the soak and print its figures; exit 1 on a failed check, 2 on bad settings."""
    from app import arguments

    parser = arguments.OneLineParser(prog="python -m app.kiosk.soak", description=__doc__.splitlines()[0])
    parser.add_argument("--hours", type=arguments.number("--hours", 0.0, 24.0 * 7, low_open=True), default=1.0,
                        help="simulated hours (default 1, at most a week)")
    parser.add_argument("--seed", type=arguments.seed, default=7)
    parser.add_argument("--profile", help="config profile name or path")
    parser.add_argument("--kiosk-config", help="site kiosk settings laid over config/kiosk.toml")
    parser.add_argument("--away", type=arguments.number("--away", 1.0, 86400.0), default=150.0,
                        help="mean seconds between visitors (default 150)")
    parser.add_argument("--json", help="also write the report as JSON to this file")
    args = parser.parse_args(argv)
    try:
        kiosk = load_kiosk_config(args.kiosk_config)
        config = replace(load_config(args.profile), seed=args.seed)
    except SettingsError as error:
        print(f"vcreature: {error}", file=sys.stderr)
        return 2
    seconds = args.hours * 3600.0
    warmup = min(300.0, seconds / 10)
    with tempfile.TemporaryDirectory(prefix="vcreature-soak-") as scratch:
        setup_logging(Path(scratch) / "logs", kiosk.logs.max_bytes, kiosk.logs.backups)
        counters = Counters(Path(scratch) / "counters.sqlite3", kiosk.counters.retention_days)
        visitor = RandomVisitor(away_mean=args.away, stay=(10.0, 120.0))
        progress = SoakStatus(seconds)
        try:
            report = soak(config, kiosk, seconds, counters=counters, visitor=visitor, sample_every=30.0,
                                  on_frame=progress)
        finally:
            close_logging()
    print("\n".join(report.lines(warmup)))
    if args.json:
        Path(args.json).write_text(json.dumps(asdict(report), indent=1), encoding="utf-8")
    failed = failures(report, warmup)
    for line in failed:
        print(f"FAILED: {line}")
    print("soak passed" if not failed else "soak FAILED")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
