"""What every sense gives the rest of the creature: the registry's `Sense` entry, the `Sensor` it
builds for a creature, the `Percept` the sensor makes each tick and the `SensedItems` attention
scores.

Attention, the `Thought`, the trace and the session logger read only these, so a new sense is a
module that defines them and one `register` line in `app/senses/registry.py`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from app.config import AttentionConfig, Config
from app.world.body import Creature
from app.world.state import WorldState

if TYPE_CHECKING:
    from app.senses.vision import LineOfSight


@dataclass(frozen=True)
class SensedItems:
    """The items of one or more senses, as attention scores them (K of them, in sense order).

    names, kinds (the sense's kind), parts (the body part an item is felt on, "" elsewhere),
    labels: (K,) tuples; pull (K,) the bottom-up attention the sense gives each (Eq. 5 for what is
    seen, Eq. 6 for what is felt); target (K, 3) where the item is, for the eyes and hands;
    size (K,) its bounding radius as sensed (0 where the sense gives none); visible (K,) the share
    of it sensed, in (0, 1]; resting (K,) bool: the creature made it itself (a paw on the table),
    so by a thing it dislikes it is no news.
    """

    names: tuple[str, ...]
    kinds: tuple[str, ...]
    parts: tuple[str, ...]
    labels: tuple[str, ...]
    pull: np.ndarray
    target: np.ndarray
    size: np.ndarray
    visible: np.ndarray
    resting: np.ndarray

    @classmethod
    def of(cls, kind: str, names: tuple[str, ...], labels: tuple[str, ...], pull: np.ndarray,
           target: np.ndarray, parts: tuple[str, ...] | None = None, size: np.ndarray | None = None,
           visible: np.ndarray | None = None, resting: np.ndarray | None = None) -> SensedItems:
        """One sense's items; what it leaves out is "" (parts), 0 (size), 1 (visible), False (resting)."""
        k = len(names)
        return cls(names, (kind,) * k, parts if parts is not None else ("",) * k, labels,
                   np.asarray(pull, dtype=float), np.asarray(target, dtype=float).reshape(-1, 3),
                   size if size is not None else np.zeros(k), visible if visible is not None else np.ones(k),
                   resting if resting is not None else np.zeros(k, dtype=bool))

    @classmethod
    def joined(cls, parts: Sequence[SensedItems]) -> SensedItems:
        """The items of several senses one after another, in the order given."""
        return cls(sum((p.names for p in parts), ()), sum((p.kinds for p in parts), ()),
                   sum((p.parts for p in parts), ()), sum((p.labels for p in parts), ()),
                   np.concatenate([p.pull for p in parts] or [np.zeros(0)]),
                   np.concatenate([p.target for p in parts] or [np.zeros((0, 3))]),
                   np.concatenate([p.size for p in parts] or [np.zeros(0)]),
                   np.concatenate([p.visible for p in parts] or [np.zeros(0)]),
                   np.concatenate([p.resting for p in parts] or [np.zeros(0, dtype=bool)]))


class Percept(Protocol):
    """One tick of one sense: a frozen dataclass of numpy arrays (shapes in its docstring)."""

    def items(self, config: AttentionConfig) -> SensedItems:
        """What attention scores of it, with its bottom-up pull under `config`'s gains."""
        ...

    def logged(self) -> dict[str, Any]:
        """The fields it adds to every trace line and session tick (rounded, JSON-ready; {} for none)."""
        ...


class Sensor(Protocol):
    """A sense at work for one creature: what it keeps between ticks (vision's ray answers)."""

    def sense(self, state: WorldState) -> Percept:
        """This tick's percept of the world."""
        ...

    def reconfigure(self, config: Config) -> None:
        """Take new tuning values; what it keeps between ticks carries on."""
        ...


#: One ongoing thing a sense logs as `<kind>_on` and `<kind>_off` session events: (subject, the
#: onset's detail, the end's detail); keyed by what makes it the same thing from tick to tick.
Episode = tuple[str, Mapping[str, Any], Mapping[str, Any]]


@dataclass(frozen=True)
class Sense:
    """A sense as the registry holds it.

    kind: its items' kind in attention, traces and logs ("visual", "touch");
    sensor: builds its `Sensor` for a creature, from the config and the world's line-of-sight
    tests (None where there are none);
    partial: its items may be partly sensed, so traces give each item's visible share;
    episodes: from a trace line, what the session log counts as begun and ended (None: no events).
    """

    kind: str
    sensor: Callable[[Creature, Config, LineOfSight | None], Sensor]
    partial: bool = False
    episodes: Callable[[Mapping[str, Any]], Mapping[tuple, Episode]] | None = None
