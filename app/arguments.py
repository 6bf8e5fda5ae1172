"""Command-line values held to the same rules as files: finite numbers in a stated range.

`number(option, low, high)` and `integer(option, low, high)` are argparse `type=` callables;
a bad value becomes argparse's error, which `OneLineParser` prints as one line naming the
option and what is allowed (exit code 2), without the usage block.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable
from typing import NoReturn

from app.bounds import MAX_DURATION, MAX_SEED


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line on stderr and exit code 2."""

    def error(self, message: str) -> NoReturn:
        """Print `prog: message` (the option and what is allowed) and exit 2."""
        print(f"{self.prog}: {message} (see --help)", file=sys.stderr)
        sys.exit(2)


def _show(value: float) -> str:
    return str(value) if isinstance(value, int) else f"{value:g}"


def _range(low: float | None, high: float | None, low_open: bool) -> str:
    if low is not None and high is not None:
        return f" in {'(' if low_open else '['}{_show(low)}, {_show(high)}]"
    if low is not None:
        return f" {'>' if low_open else '>='} {_show(low)}"
    return f" <= {_show(high)}" if high is not None else ""


def number(option: str, low: float | None = None, high: float | None = None,
           low_open: bool = False) -> Callable[[str], float]:
    """A finite float within [low, high] (low excluded with `low_open`)."""
    def parse(text: str) -> float:
        allowed = f"expected a finite number{_range(low, high, low_open)}"
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r}: {allowed}") from None
        below = low is not None and (value <= low if low_open else value < low)
        if not math.isfinite(value) or below or (high is not None and value > high):
            raise argparse.ArgumentTypeError(f"{text!r}: {allowed}")
        return value
    parse.__name__ = option.lstrip("-")  # argparse names the type in some messages
    return parse


def integer(option: str, low: int | None = None, high: int | None = None) -> Callable[[str], int]:
    """A whole number within [low, high]."""
    def parse(text: str) -> int:
        allowed = f"expected a whole number{_range(low, high, False)}"
        try:
            value = int(text.strip())
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r}: {allowed}") from None
        if (low is not None and value < low) or (high is not None and value > high):
            raise argparse.ArgumentTypeError(f"{text!r}: {allowed}")
        return value
    parse.__name__ = option.lstrip("-")
    return parse


#: --seed everywhere: what numpy's generator and the manifests take.
seed = integer("--seed", 0, MAX_SEED)
#: --seconds of a run (kiosk, device test): more than nothing, at most a day.
seconds = number("--seconds", 0.0, MAX_DURATION, low_open=True)
