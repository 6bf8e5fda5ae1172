"""The kiosk's subcommands: `kiosk-stats`, `kiosk-pin`, `kiosk` (the exhibit window) and `kiosk --headless`.

`add_commands(subparsers)` registers them on the `vcreature` parser; each sets `func`, which
returns the exit code.  Bad settings raise `SettingsError`, which the CLI prints as one line
and turns into exit code 2 (`main` here does the same, for running this module alone).
"""

from __future__ import annotations

import argparse
import getpass
import sys
import tempfile
from dataclasses import replace
from pathlib import Path
from typing import Any

from app.settings import SettingsError


def _kiosk_config(args: argparse.Namespace) -> Any:
    from app.kiosk.kiosk_config import load_kiosk_config

    return load_kiosk_config(args.kiosk_config)


def cmd_stats(args: argparse.Namespace) -> int:
    """Print the anonymous counters stored in the counters database."""
    from app.kiosk.counters import format_stats, read_counters
    from app.readonly_db import NotADatabase

    path = Path(args.db) if args.db else _kiosk_config(args).counters_path
    if not path.exists():
        raise SettingsError(str(path), "", "no counters database here yet (the kiosk has not run)")
    if path.is_dir():
        raise SettingsError(str(path), "", "is a folder; --db needs the counters database file")
    try:
        totals, rows = read_counters(path)  # read-only: nothing is added, not even uptime
    except NotADatabase as error:
        raise SettingsError(str(path), "", str(error).removeprefix(f"{path}: ")) from None
    print(format_stats(totals, len(rows)))
    if args.hours:
        for hour, values in rows[-args.hours:]:
            shown = ", ".join(f"{k} {v:.0f}" for k, v in values.items() if v)
            print(f"  {hour}  {shown or '-'}")
    return 0


def cmd_pin(args: argparse.Namespace) -> int:
    """Ask for a PIN twice (or read one line from stdin) and print the kiosk.toml line holding its hash."""
    from app.kiosk.pin import hash_pin, is_pin

    if args.stdin:
        pin = sys.stdin.readline().strip()
    else:
        try:
            pin = getpass.getpass("operator PIN (digits): ")
            if getpass.getpass("again: ") != pin:
                raise SettingsError("kiosk-pin", "", "the two PINs differ")
        except EOFError:
            raise SettingsError("kiosk-pin", "", "no PIN typed (no terminal?); give it on one line with "
                                "--stdin") from None
    if not is_pin(pin):
        raise SettingsError("kiosk-pin", "", "the PIN must be 4 to 12 of the digits 0-9 (the menu's keys type "
                            "only those)")
    try:
        line = f'pin_hash = "{hash_pin(pin, args.iterations)}"'
    except ValueError as error:  # too few iterations
        raise SettingsError("kiosk-pin", "--iterations", str(error)) from None
    print(line)
    return 0


def cmd_kiosk(args: argparse.Namespace) -> int:
    """Run the kiosk: the exhibit window until the operator quits; with --headless, simulated
    visitors for --seconds of simulated time."""
    if not args.headless:
        from app.entry.terminal import parse_size
        from app.window.kiosk_app import run_kiosk_window

        width, height = parse_size(args.size)
        kiosk = _kiosk_config(args)
        if args.profile is not None:
            from app.config import load_config

            load_config(args.profile)  # a bad profile is reported before any window opens
        if args.device is not None:
            from app.devices.base import DeviceError
            from app.devices.choice import choose_device

            try:
                choose_device(args.device)
            except DeviceError as error:
                raise SettingsError("--device", args.device, str(error)) from None
        return run_kiosk_window(kiosk, args.profile, windowed=args.windowed, size=(width, height),
                                verbose=args.verbose, device=args.device, physics=args.physics)
    from app.config import load_config
    from app.kiosk.counters import Counters
    from app.kiosk.headless import soak
    from app.kiosk.logs import close_logging, setup_logging
    from app.kiosk.notify import notifier_from_env

    kiosk = _kiosk_config(args)
    config = load_config(args.profile)
    if args.seed is not None:
        config = replace(config, seed=args.seed)
    scratch = None
    if args.scratch:
        scratch = tempfile.TemporaryDirectory(prefix="vcreature-kiosk-")
        db, logs = Path(scratch.name) / "counters.sqlite3", Path(scratch.name) / "logs"
    else:
        db, logs = kiosk.counters_path, kiosk.log_dir
    setup_logging(logs, kiosk.logs.max_bytes, kiosk.logs.backups, echo=args.verbose)
    counters = Counters(db, kiosk.counters.retention_days)
    notifier = notifier_from_env()
    try:
        report = soak(config, kiosk, args.seconds, counters=counters, notifier=notifier)
    finally:
        notifier.close()
        close_logging()
        if scratch is not None:
            scratch.cleanup()
    print("\n".join(report.lines(min(60.0, args.seconds / 10))))
    return 0


def add_commands(subparsers: Any) -> None:
    """Register kiosk-stats, kiosk-pin and kiosk on the `vcreature` subparsers."""
    from app import arguments
    from app.kiosk.pin import DEFAULT_ITERATIONS, MAX_ITERATIONS, MIN_ITERATIONS

    p = subparsers.add_parser("kiosk-stats", help="print the exhibit's anonymous operation counters")
    p.add_argument("--kiosk-config", help="site kiosk settings laid over config/kiosk.toml")
    p.add_argument("--db", help="counters database (default: counters.db from the kiosk settings)")
    p.add_argument("--hours", type=arguments.integer("--hours", 0, 10**6), default=0,
                   help="also list the last N hourly rows")
    p.set_defaults(func=cmd_stats)
    p = subparsers.add_parser("kiosk-pin", help="hash an operator PIN for operator.pin_hash in kiosk.toml")
    p.add_argument("--stdin", action="store_true", help="read the PIN from one line of stdin (for scripts)")
    p.add_argument("--iterations", type=arguments.integer("--iterations", MIN_ITERATIONS, MAX_ITERATIONS),
                   default=DEFAULT_ITERATIONS,
                   help=f"PBKDF2 iterations, {MIN_ITERATIONS} to {MAX_ITERATIONS} (default {DEFAULT_ITERATIONS})")
    p.set_defaults(func=cmd_pin)
    p = subparsers.add_parser("kiosk", help="run as an unattended exhibit (fullscreen window; --headless: soak runs)")
    p.add_argument("--kiosk-config", help="site kiosk settings laid over config/kiosk.toml")
    p.add_argument("--profile", help="config profile name (config/NAME.toml) or path")
    p.add_argument("--headless", action="store_true", help="no window: random simulated visitors")
    p.add_argument("--windowed", action="store_true",
                   help="an ordinary window instead of fullscreen (for testing the kiosk on a desktop)")
    p.add_argument("--size", default="1280x720", help="with --windowed: window size WIDTHxHEIGHT")
    p.add_argument("--seconds", type=arguments.seconds, default=60.0,
                   help="with --headless: simulated seconds to run (at most a day)")
    p.add_argument("--seed", type=arguments.seed)
    p.add_argument("--scratch", action="store_true",
                   help="with --headless: counters and logs in a temporary folder, not the configured ones")
    p.add_argument("--verbose", action="store_true", help="also log to stderr")
    p.add_argument("--device", help="input device at start (default: the first of input.devices)")
    p.add_argument("--physics", default="process", choices=("process", "inline"),
                   help="the simulation in its own process (default) or in the window's")
    p.set_defaults(func=cmd_kiosk)
