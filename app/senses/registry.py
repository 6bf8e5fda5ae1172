"""The registry of senses: which senses the creature has, in the order attention lists their items.

Attention, the agent's `Thought`, the trace and the session logger take what they sense from here,
so a new sense is its own module in `app/senses/` (a `Sense` entry, its `Sensor` and `Percept`,
see `app/senses/items.py`) and one `register` line below.  A runtime takes the senses registered
when it is built and keeps them for its life.
"""

from __future__ import annotations

from app.senses.items import Sense
from app.senses.touch import TOUCH_SENSE
from app.senses.vision import VISION

_SENSES: dict[str, Sense] = {}


def register(sense: Sense) -> Sense:
    """Add a sense after those registered (its items follow theirs); a kind is registered once."""
    if sense.kind == "memory":
        raise ValueError("'memory' is the kind of attention's remembered items, not a sense's")
    if sense.kind in _SENSES:
        raise ValueError(f"a sense of kind {sense.kind!r} is registered already")
    _SENSES[sense.kind] = sense
    return sense


def unregister(kind: str) -> None:
    """Take a sense out again (runtimes built before keep it)."""
    del _SENSES[kind]


def senses() -> tuple[Sense, ...]:
    """The registered senses, in registration order."""
    return tuple(_SENSES.values())


def sense_of(kind: str) -> Sense | None:
    """The registered sense of a kind (None: remembered items, or a sense no longer registered)."""
    return _SENSES.get(kind)


register(VISION)
register(TOUCH_SENSE)
